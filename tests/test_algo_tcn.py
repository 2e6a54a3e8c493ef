"""TCN: the loss on hand-made embeddings, its negatives, a step that lowers it, the run."""

from __future__ import annotations

import pytest
import torch
from pydantic import ValidationError
from test_algo_registry import (
    algo_config,
    fixed_batch,
    seeded_algo_and_encoder,
    steps_lower_the_loss,
)

from xirl_core import encoder_runs
from xirl_core import run_folder as rf
from xirl_core.config.losses import TCNLossConfig
from xirl_core.errors import XirlError
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.losses.tcn import draw_negatives, tcn_loss
from xirl_core.pretrain import pretrain

# Six unit vectors: frames 0-1 at (1, 0), 2-3 at (0.6, 0.8), 4-5 at (0, 1).
SIX = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.6, 0.8], [0.6, 0.8], [0.0, 1.0], [0.0, 1.0]])


def settings(**changes) -> dict:
    """The loss's settings: TCNLossConfig's defaults (the reference's) with ``changes``."""
    return TCNLossConfig(**changes).model_dump()


def test_loss_of_hand_made_embeddings():
    """With neg_radius 4 in a window of 6, only frames 0 and 5 have a negative (each
    other), so the draws do not matter. Squared distances: |e1 - e2|^2 = 0.8,
    |e3 - e4|^2 = 0.4, |e0 - e5|^2 = 2; temperature 4:

    anchor 0: pos 1 -> 0;        two negatives 5: 2 * (1 - 2/4)^2 = 0.5   -> 0.5
    anchor 1: pos 0, 2 -> 0.8/4 = 0.2                                      -> 0.2
    anchor 2: pos 1, 3 -> 0.2                                              -> 0.2
    anchor 3: pos 2, 4 -> 0.4/4 = 0.1                                      -> 0.1
    anchor 4: pos 3, 5 -> 0.1                                              -> 0.1
    anchor 5: pos 4 -> 0;        two negatives 0: 0.5                      -> 0.5
    mean: 1.6 / 6
    """
    idx = torch.arange(6).unsqueeze(0)
    loss = tcn_loss(SIX.unsqueeze(0), idx, **settings(temperature=4.0))
    assert loss.item() == pytest.approx(1.6 / 6, abs=1e-6)
    # The reference's temperature 0.1: every negative is 20 away (no hinge), positives x 40.
    reference = tcn_loss(SIX.unsqueeze(0), idx, **settings())
    assert reference.item() == pytest.approx((8 + 8 + 4 + 4) / 6, abs=1e-5)
    # Two videos: the mean over all 12 anchors; unnormalised input is normalised first.
    two = torch.arange(6).repeat(2, 1)
    both = tcn_loss(torch.stack([SIX, 3 * SIX]), two, **settings(temperature=4.0))
    assert both.item() == pytest.approx(1.6 / 6, abs=1e-6)


def test_negatives_are_far_enough_and_seeded():
    idx = torch.tensor([[3, 4, 5, 6, 7, 8, 9, 10, 11, 12]])
    gen = torch.Generator().manual_seed(1)
    negatives, has = draw_negatives(idx, neg_radius=4, num_negatives=2, generator=gen)
    assert negatives.shape == (1, 10, 2)
    gaps = (idx[0].unsqueeze(-1) - idx[0][negatives[0]]).abs()
    assert bool((gaps[has[0]] > 4).all())
    assert has[0].tolist() == [True] * 5 + [True] * 5  # 10 frames: everyone has one
    again, _ = draw_negatives(idx, 4, 2, torch.Generator().manual_seed(1))
    assert torch.equal(negatives, again)
    _, few = draw_negatives(torch.arange(6).unsqueeze(0), 4, 2)
    assert few[0].tolist() == [True, False, False, False, False, True]


def test_bad_inputs_are_refused():
    with pytest.raises(XirlError, match="TCN needs embeddings"):
        tcn_loss(torch.zeros(6, 2), torch.arange(6), **settings())
    # The settings are validated once, by the config.
    with pytest.raises(ValidationError, match="temperature"):
        TCNLossConfig(temperature=0.0)
    with pytest.raises(ValidationError, match=r"neg_radius \(1\) must be at least pos_radius"):
        TCNLossConfig(pos_radius=2, neg_radius=1)


def test_a_training_step_lowers_the_loss(tiny_dataset, one_thread):
    config = algo_config(tiny_dataset, "tcn")
    algo, encoder = seeded_algo_and_encoder(config)
    before, after = steps_lower_the_loss(algo, encoder, fixed_batch(tiny_dataset, config))
    assert after < before


def test_run_uses_windows_and_resumes_to_the_same_weights(tiny_dataset, tmp_path, one_thread):
    """The negatives' generator is checkpointed: a run resumed at iteration 3 ends with
    the weights of an uninterrupted run."""
    whole = pretrain(algo_config(tiny_dataset, "tcn", {"train": {"max_iters": 6}}), tmp_path / "a")
    part = pretrain(algo_config(tiny_dataset, "tcn", {"train": {"max_iters": 3}}), tmp_path / "b")
    pretrain(algo_config(tiny_dataset, "tcn", {"train": {"max_iters": 6}}), part)
    a, b = encoder_runs.load_checkpoint(whole), encoder_runs.load_checkpoint(part)
    assert a["iteration"] == b["iteration"] == 6
    assert all(torch.equal(v, b["model"][k]) for k, v in a["model"].items())
    assert rf.read_config(whole, PRETRAINING_RUN).data.frames_per_video == 6
