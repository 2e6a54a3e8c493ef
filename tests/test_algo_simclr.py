"""SimCLR: NT-Xent on hand-made views, the batches' second view augmented per frame, a
step that lowers the loss, and a resumed run that ends where an uninterrupted one does."""

from __future__ import annotations

import math

import pytest
import torch
from test_algo_registry import (
    CPU,
    algo_config,
    fixed_batch,
    seeded_algo_and_encoder,
    steps_lower_the_loss,
)

from xirl_core import encoder_runs
from xirl_core import run_folder as rf
from xirl_core.data.frame_cache import FrameCache
from xirl_core.data.samplers import make_frame_sampler
from xirl_core.errors import XirlError
from xirl_core.losses.simclr import nt_xent_loss
from xirl_core.pretrain import pretrain
from xirl_core.pretrain.batches import BatchSource
from xirl_core.pretrain.factory import build_augment


def test_loss_of_hand_made_views():
    """Two frames, both views equal: e1 and e2 orthogonal, temperature 1. Row of e1:
    itself masked, its other view at cosine 1, the two views of e2 at 0:
    -log(e / (e + 2)) = log(1 + 2 / e) for each of the 4 rows."""
    a = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    assert nt_xent_loss(a, a.clone(), 1.0).item() == pytest.approx(math.log(1 + 2 / math.e))
    # Scale does not matter (cosine); swapping the views' order pairs the wrong frames.
    assert nt_xent_loss(3 * a, a, 1.0).item() == pytest.approx(math.log(1 + 2 / math.e))
    swapped = nt_xent_loss(a, a.flip(0), 1.0).item()
    assert swapped == pytest.approx(math.log(1 + (1 + math.e) / 1.0), rel=1e-6)
    assert nt_xent_loss(a, a, 0.1).item() < nt_xent_loss(a, a, 1.0).item()
    with pytest.raises(XirlError, match="two views"):
        nt_xent_loss(a, a[:1], 0.1)


def test_batches_hold_two_views_augmented_per_frame(tiny_dataset):
    config = algo_config(tiny_dataset, "simclr")
    cache = FrameCache.load(tiny_dataset, "train", None, 16)
    source = BatchSource(
        cache,
        make_frame_sampler("uniform"),
        3,
        6,
        build_augment(config.augment),
        7,
        second_view=True,
        augment_per_frame=True,
    )
    state = source.state_dict()
    batch = source.next(CPU)
    assert batch.second_view is not None and batch.second_view.shape == batch.frames.shape
    assert not torch.equal(batch.frames, batch.second_view)  # independent draws
    source.load_state_dict(state)
    again = source.next(CPU)
    assert torch.equal(again.frames, batch.frames)
    assert torch.equal(again.second_view, batch.second_view)
    # Per frame: copies of one frame come out different, where one draw per video
    # (TCC's) changes them all alike.
    plain = BatchSource(
        cache, make_frame_sampler("uniform"), 3, 6, build_augment(config.augment), 7
    )
    assert plain.next(CPU).second_view is None
    same = batch.frames[:1, :1].expand(1, 6, -1, -1, -1).contiguous()
    per_frame, per_video = source._augmented(same), plain._augmented(same)
    assert all(torch.equal(per_video[0, 0], f) for f in per_video[0])
    assert not all(torch.equal(per_frame[0, 0], f) for f in per_frame[0])


def test_a_training_step_lowers_the_loss(tiny_dataset, one_thread):
    config = algo_config(tiny_dataset, "simclr")
    algo, encoder = seeded_algo_and_encoder(config)
    batch = fixed_batch(tiny_dataset, config)
    assert torch.equal(batch.second_view, batch.frames)  # validation: un-augmented views
    before, after = steps_lower_the_loss(algo, encoder, batch)
    assert after < before


def test_a_resumed_run_ends_where_an_uninterrupted_one_does(tiny_dataset, tmp_path, one_thread):
    whole = pretrain(algo_config(tiny_dataset, "simclr"), tmp_path / "whole")
    part = pretrain(
        algo_config(tiny_dataset, "simclr", {"train": {"max_iters": 3}}), tmp_path / "p"
    )
    pretrain(algo_config(tiny_dataset, "simclr"), part)
    a, b = encoder_runs.load_checkpoint(whole), encoder_runs.load_checkpoint(part)
    assert a["iteration"] == b["iteration"] == 6
    assert all(torch.equal(v, b["model"][k]) for k, v in a["model"].items())
    losses = [r["valid/loss"] for r in rf.read_metrics(whole) if "valid/loss" in r]
    assert len(losses) == 3 and all(math.isfinite(x) for x in losses)
