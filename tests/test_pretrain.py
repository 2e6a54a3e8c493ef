"""pretrain: config round trip, the run folder, learning on a fixed batch, resuming,
refusals, and the untrained control."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from conftest import make_dataset

from xirl_core import encoder_runs
from xirl_core import run_folder as rf
from xirl_core.algos import ALGORITHMS
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.data.frame_cache import FrameCache
from xirl_core.data.samplers import make_frame_sampler
from xirl_core.encoder_runs import build_encoder
from xirl_core.errors import DatasetError, RunError, XirlError
from xirl_core.pretrain import pretrain, training_embodiments, write_untrained_run
from xirl_core.pretrain.batches import BatchSource, fixed_batches
from xirl_core.pretrain.factory import build_algorithm, build_augment

CPU = torch.device("cpu")
TIMING = ("time_s", "train/s_per_iter", "train/data_share")  # differ run to run


def tiny_config(root, **train) -> PretrainConfig:
    return PretrainConfig.model_validate(
        {
            "data": {
                "root": str(root),
                "image_size": 16,
                "frames_per_video": 6,
                "videos_per_batch": 3,
                "load_workers": 1,
            },
            "model": {"width": 4, "depth": 2, "embedding_dim": 8},
            "optim": {"lr": 1e-3},
            "loss": {"temperature": 0.1},
            "train": {
                "max_iters": 6,
                "log_every": 2,
                "eval_every": 3,
                "checkpoint_every": 3,
                "eval_batches": 1,
                "device": "cpu",
                "num_threads": 1,
                **train,
            },
        }
    )


def test_config_yaml_round_trip_and_aliases(tmp_path):
    config = tiny_config(tmp_path)
    assert PretrainConfig.from_yaml(config.to_yaml()) == config
    assert PretrainConfig(algo="xirl").algo == "tcc" and set(ALGORITHMS) >= {"tcc", "xirl"}
    for name, field in PretrainConfig.model_fields.items():
        assert field.description, name
        sub = field.annotation
        for sub_name, sub_field in getattr(sub, "model_fields", {}).items():
            assert sub_field.description, f"{name}.{sub_name}"


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"algo": "byol"}, "unknown algorithm 'byol'; known: tcc, xirl, tcn, lifs"),
        ({"model": {"encoder": "resnet"}}, "unknown encoder 'resnet'; known: small_cnn, resnet18"),
        ({"model": {"init": "imagenet"}}, "init 'imagenet' needs encoder 'resnet18'"),
        ({"preset": "gpu"}, "unknown preset 'gpu'; known: paper, cpu, cpu-small"),
        ({"loss": {"loss_type": "mse"}}, "unknown TCC loss type 'mse'"),
        ({"data": {"embodiments": "gripper", "holdout": "gripper"}}, "cannot be trained on"),
        ({"data": {"holdout": "a/b"}}, "'a/b' cannot be a category folder's name"),
        ({"train": {"lr": 1}}, "Extra inputs are not permitted"),
    ],
)
def test_bad_config_is_refused_by_name(data, message):
    with pytest.raises(ValueError, match=message):
        PretrainConfig.model_validate(data)


def test_holdout_leaves_one_embodiment_out(tiny_dataset):
    config = tiny_config(tiny_dataset)
    assert training_embodiments(config) == ["gripper", "longstick"]
    held = config.model_copy(update={"data": config.data.model_copy(update={"holdout": "gripper"})})
    assert training_embodiments(held) == ["longstick"]


def test_training_lowers_the_loss_on_a_fixed_batch(tiny_dataset, one_thread):
    config = tiny_config(tiny_dataset)
    algo = build_algorithm(config)
    cache = FrameCache.load(tiny_dataset, "train", None, 16)
    (batch,) = fixed_batches(cache, make_frame_sampler(algo.frame_sampler), 4, 8, 1, 0, CPU)
    torch.manual_seed(0)
    encoder = build_encoder(config.model.model_copy(update={"width": 8}))
    opt = torch.optim.Adam(encoder.parameters(), lr=1e-2)  # measured: 0.085 -> 0.019
    losses = []
    for _ in range(20):
        loss = algo.compute_loss(encoder, batch)["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.5 * losses[0]


def test_batches_mix_videos_and_replay_from_their_state(tiny_dataset):
    cache = FrameCache.load(tiny_dataset, "train", None, 16)
    config = tiny_config(tiny_dataset)
    source = BatchSource(
        cache, make_frame_sampler("uniform"), 3, 6, build_augment(config.augment), 7
    )
    state = source.state_dict()
    first = source.next(CPU)
    assert first.frames.shape[:2] == first.frame_idxs.shape and first.frames.shape[2:] == (
        3,
        16,
        16,
    )
    assert first.frame_idxs.shape[1] == min(6, int(first.num_frames.min()))
    source.load_state_dict(state)
    assert torch.equal(source.next(CPU).frames, first.frames)


def test_run_folder_contents(tiny_dataset, tmp_path):
    logged = []
    run = pretrain(tiny_config(tiny_dataset), tmp_path / "run", on_log=logged.append)
    assert PretrainConfig.load_yaml(run / "config.yaml") == tiny_config(tiny_dataset)
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["algo"] == "tcc" and meta["status"] == "finished" and meta["iterations"] == 6
    assert meta["embodiments"] == ["gripper", "longstick"] and meta["holdout"] is None
    assert meta["image_size"] == 16 and meta["device"] == "cpu" and meta["wall_clock_s"] > 0
    assert meta["train_videos"] == {"gripper": 4, "longstick": 4} and "torch" in meta["versions"]
    records = rf.read_metrics(run)
    assert records == logged
    assert [r["iter"] for r in records if "train/loss" in r] == [2, 4, 6]
    assert [r["iter"] for r in records if "valid/loss" in r] == [0, 3, 6]
    evals = [r for r in records if "valid/loss" in r]
    for emb in ("gripper", "longstick"):  # every embodiment's own figures, each evaluation
        assert all(f"valid/loss/{emb}" in r for r in evals)
        assert all(-1.0 <= r[f"valid/tau/{emb}"] <= 1.0 for r in evals)
        assert all(-1.0 <= r[f"valid/tau_cross/{emb}"] <= 1.0 for r in evals)
    assert all(0.0 <= r["train/data_share"] <= 1.0 for r in records if "train/loss" in r)
    assert meta["init_weights"] == "random" and meta["precision"] in ("fp32", "bf16")
    assert meta["dataset_manifest_sha256"] is None  # the hand-made dataset has no manifest
    assert meta["versions"]["code"].startswith(meta["versions"]["xirl"])
    assert [p.name for p in encoder_runs.list_checkpoints(run)] == [
        "iter_0000003.pt",
        "iter_0000006.pt",
    ]
    state = torch.load(run / "checkpoints" / "iter_0000006.pt", weights_only=True)
    assert state["iteration"] == 6 and {"model", "optimizer", "rng"} <= set(state)


def test_only_the_newest_checkpoints_are_kept(tiny_dataset, tmp_path):
    config = tiny_config(tiny_dataset, checkpoint_every=1, keep_checkpoints=2, eval_videos=0)
    run = pretrain(config, tmp_path / "run")
    assert [p.name for p in encoder_runs.list_checkpoints(run)] == [
        "iter_0000005.pt",
        "iter_0000006.pt",
    ]
    assert encoder_runs.latest_checkpoint(run).name == "iter_0000006.pt"


def test_the_held_out_embodiment_is_evaluated_not_trained(tiny_dataset, tmp_path):
    config = tiny_config(tiny_dataset, max_iters=1).to_dict()
    config["data"]["holdout"] = "longstick"
    run = pretrain(PretrainConfig.model_validate(config), tmp_path / "run")
    last = [r for r in rf.read_metrics(run) if "valid/loss" in r][-1]
    assert {"valid/tau/longstick", "valid/tau_cross/longstick", "valid/loss/longstick"} <= set(last)


KILLABLE_RUN = """
import sys, time
from pathlib import Path
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.pretrain import pretrain
config = PretrainConfig.load_yaml(Path(sys.argv[1]))
pretrain(config, Path(sys.argv[2]), on_log=lambda record: time.sleep(0.3))
"""


@pytest.mark.slow  # a pretraining killed and resumed, against an uninterrupted one
def test_a_killed_run_resumes_to_the_uninterrupted_result(tiny_dataset, tmp_path):
    config = tiny_config(tiny_dataset, max_iters=12, log_every=1, checkpoint_every=2)
    config_file = tmp_path / "config.yaml"
    config.save_yaml(config_file)
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", KILLABLE_RUN, str(config_file), str(killed)])
    try:
        deadline = time.monotonic() + 60
        while not encoder_runs.list_checkpoints(killed) and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.kill()  # SIGKILL: no chance to clean up
    finally:
        proc.wait()
    cut = encoder_runs.load_checkpoint(killed)["iteration"]
    assert proc.returncode != 0 and 0 < cut < 12
    pretrain(config, killed)
    whole = pretrain(config, tmp_path / "whole")
    a, b = encoder_runs.load_checkpoint(whole), encoder_runs.load_checkpoint(killed)
    assert b["iteration"] == 12
    assert all(torch.equal(v, b["model"][k]) for k, v in a["model"].items())
    strip = [
        {k: v for k, v in r.items() if "time" not in k and "s_per" not in k and "share" not in k}
        for r in rf.read_metrics(whole)
    ]
    again = [
        {k: v for k, v in r.items() if "time" not in k and "s_per" not in k and "share" not in k}
        for r in rf.read_metrics(killed)
    ]
    assert again == strip


def test_a_resumed_run_ends_where_an_uninterrupted_one_does(tiny_dataset, tmp_path):
    whole = pretrain(tiny_config(tiny_dataset, max_iters=8), tmp_path / "whole")
    part = pretrain(tiny_config(tiny_dataset, max_iters=3), tmp_path / "part")
    assert encoder_runs.load_checkpoint(part)["iteration"] == 3
    pretrain(tiny_config(tiny_dataset, max_iters=8), part)
    a, b = encoder_runs.load_checkpoint(whole), encoder_runs.load_checkpoint(part)
    assert b["iteration"] == 8
    for key, value in a["model"].items():
        assert torch.equal(value, b["model"][key]), key
    iters = [r["iter"] for r in rf.read_metrics(part) if "train/loss" in r]
    assert iters == sorted(set(iters)) and iters[-1] == 8
    assert json.loads((part / "metadata.json").read_text())["iterations"] == 8


def test_a_resume_between_two_records_logs_the_uninterrupted_records(tiny_dataset, tmp_path):
    # A stop saves at the iteration it came in, between two records (here a checkpoint
    # at 6 with records every 4): the record at 8 still averages iterations 5 to 8.
    config = tiny_config(
        tiny_dataset, max_iters=8, log_every=4, checkpoint_every=6, keep_checkpoints=2
    )
    whole = pretrain(config, tmp_path / "whole")
    cut = tmp_path / "cut"
    shutil.copytree(whole, cut)
    encoder_runs.latest_checkpoint(cut).unlink()  # as if stopped at iteration 6
    assert encoder_runs.load_checkpoint(cut)["log_window"]["frames"] == [6, 6]
    pretrain(config, cut)
    timeless = [
        [{k: v for k, v in r.items() if k not in TIMING} for r in rf.read_metrics(run)]
        for run in (whole, cut)
    ]
    assert [r["iter"] for r in timeless[1] if "train/loss" in r] == [4, 8]
    assert timeless[1] == timeless[0]


def test_resume_drops_metrics_logged_after_the_checkpoint(tiny_dataset, tmp_path):
    run = pretrain(tiny_config(tiny_dataset, max_iters=3), tmp_path / "run")
    with open(run / rf.METRICS_FILE, "a") as f:  # as if killed after logging iteration 4
        f.write(json.dumps({"iter": 4, "train/loss": 9.0}) + "\n" + '{"iter": 5, "tr')
    pretrain(tiny_config(tiny_dataset, max_iters=4), run)
    records = [r for r in rf.read_metrics(run) if "train/loss" in r]
    assert [r["iter"] for r in records] == [2, 3, 4] and records[-1]["train/loss"] != 9.0


def test_finished_run_called_again_changes_nothing(tiny_dataset, tmp_path):
    run = pretrain(tiny_config(tiny_dataset, max_iters=2), tmp_path / "run")
    before = encoder_runs.latest_checkpoint(run).read_bytes()
    pretrain(tiny_config(tiny_dataset, max_iters=2), run)
    assert encoder_runs.latest_checkpoint(run).read_bytes() == before
    with pytest.raises(RunError, match="past max_iters 1"):
        pretrain(tiny_config(tiny_dataset, max_iters=1), run)


def test_other_settings_or_a_foreign_folder_are_refused(tiny_dataset, tmp_path):
    run = pretrain(tiny_config(tiny_dataset, max_iters=1), tmp_path / "run")
    other = tiny_config(tiny_dataset, max_iters=1, seed=5)
    with pytest.raises(RunError, match=r"other settings \(train.seed: 1 -> 5\)"):
        pretrain(other, run)
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("mine")
    with pytest.raises(RunError, match="is not empty and holds no config.yaml"):
        pretrain(other, tmp_path / "junk")


def test_untrained_control_has_the_seeded_initial_weights(tiny_dataset, tmp_path):
    config = tiny_config(tiny_dataset)
    run = write_untrained_run(config, tmp_path / "control")
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["untrained"] and meta["iterations"] == 0
    assert PretrainConfig.load_yaml(run / "config.yaml").train.max_iters == 0
    torch.manual_seed(config.train.seed)
    fresh = build_encoder(config.model).state_dict()
    saved = encoder_runs.load_checkpoint(run)["model"]
    assert all(torch.equal(fresh[k], saved[k]) for k in fresh)
    assert [r["iter"] for r in rf.read_metrics(run)] == [0]
    embedder = encoder_runs.load_embedder(run)
    out = embedder.embed(np.zeros((2, 24, 24, 3), np.uint8))
    assert out.shape == (2, 8)


def test_holdout_run_trains_on_the_others_only(tiny_dataset, tmp_path):
    config = tiny_config(tiny_dataset, max_iters=1)
    config = config.model_copy(
        update={"data": config.data.model_copy(update={"holdout": "longstick"})}
    )
    run = pretrain(PretrainConfig.model_validate(config.to_dict()), tmp_path / "run")
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["embodiments"] == ["gripper"] and meta["holdout"] == "longstick"
    assert meta["train_videos"] == {"gripper": 4}


def test_a_diverging_loss_stops_the_run_with_a_hint(tiny_dataset, tmp_path, monkeypatch):
    from xirl_core.algos.tcc import TCC

    monkeypatch.setattr(TCC, "_loss", lambda self, embs, batch: embs.sum() * float("nan"))
    with pytest.raises(RunError, match="loss became nan at iteration 1 .* lower optim.lr"):
        pretrain(tiny_config(tiny_dataset), tmp_path / "run")


def test_metrics_also_go_to_tensorboard_when_it_is_installed(tiny_dataset, tmp_path, monkeypatch):
    import types

    scalars = []

    class FakeWriter:
        def __init__(self, folder):
            self.folder = folder

        def add_scalar(self, key, value, step):
            scalars.append((key, value, step))

        def close(self):
            scalars.append(("closed", None, None))

    fake = types.ModuleType("torch.utils.tensorboard")
    fake.SummaryWriter = FakeWriter
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", fake)
    pretrain(tiny_config(tiny_dataset, eval_videos=0), tmp_path / "run")
    keys = {k for k, _, _ in scalars}
    assert {"train/loss", "valid/loss", "closed"} <= keys and "iter" not in keys
    assert ("train/loss", 2) in {(k, s) for k, _, s in scalars}
    off = tiny_config(tiny_dataset, eval_videos=0, tensorboard=False)
    scalars.clear()
    pretrain(off, tmp_path / "quiet")
    assert scalars == []


# valid/loss by iteration, for the early-stopping tests: the best at 9, then two worse.
SCRIPTED_LOSSES = {0: 1.0, 3: 0.5, 6: 0.7, 9: 0.4, 12: 0.6, 15: 0.45, 18: 0.1}


@pytest.fixture
def scripted_valid_loss(monkeypatch):
    from xirl_core.pretrain.trainer import _Trainer

    monkeypatch.setattr(
        _Trainer, "_evaluate", lambda self: {"valid/loss": SCRIPTED_LOSSES[self.iteration]}
    )


def test_early_stopping_keeps_the_best_weights_as_the_model(
    tiny_dataset, tmp_path, scripted_valid_loss
):
    notes = []
    config = tiny_config(tiny_dataset, max_iters=30, early_stopping_patience=2, log_every=3)
    run = pretrain(config, tmp_path / "run", on_note=notes.append)
    latest = encoder_runs.load_checkpoint(run)
    assert latest["iteration"] == 15  # 12 and 15 brought no new best after 9
    assert latest["early_stopping"] == {"best_loss": 0.4, "best_iter": 9, "evals_since_best": 2}
    best = torch.load(encoder_runs.best_checkpoint(run), weights_only=True)
    assert best["iteration"] == 9 and best["valid_loss"] == 0.4
    assert encoder_runs.model_checkpoint(run) == run / "checkpoints" / "best.pt"
    assert any(not torch.equal(v, latest["model"][k]) for k, v in best["model"].items())
    embedder = encoder_runs.load_embedder(run)
    assert all(torch.equal(v, embedder.encoder.state_dict()[k]) for k, v in best["model"].items())
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["stopped_early"] and meta["iterations"] == 15
    assert meta["model_checkpoint"] == "checkpoints/best.pt"
    assert "stopped early at iteration 15" in notes[-1] and "iteration 9" in notes[-1]
    assert max(r["iter"] for r in rf.read_metrics(run)) == 15
    before = encoder_runs.latest_checkpoint(run).read_bytes()
    pretrain(config, run)  # a stopped run called again changes nothing
    assert encoder_runs.latest_checkpoint(run).read_bytes() == before


def test_a_resumed_early_stopping_run_stops_where_an_uninterrupted_one_does(
    tiny_dataset, tmp_path, scripted_valid_loss
):
    whole = pretrain(
        tiny_config(tiny_dataset, max_iters=30, early_stopping_patience=2), tmp_path / "whole"
    )
    part = pretrain(
        tiny_config(tiny_dataset, max_iters=6, early_stopping_patience=2), tmp_path / "part"
    )
    assert encoder_runs.load_checkpoint(part)["iteration"] == 6
    pretrain(tiny_config(tiny_dataset, max_iters=30, early_stopping_patience=2), part)
    a, b = encoder_runs.load_checkpoint(whole), encoder_runs.load_checkpoint(part)
    assert a["iteration"] == b["iteration"] == 15
    assert all(torch.equal(v, b["model"][k]) for k, v in a["model"].items())
    best_a = torch.load(encoder_runs.best_checkpoint(whole), weights_only=True)
    best_b = torch.load(encoder_runs.best_checkpoint(part), weights_only=True)
    assert best_a["iteration"] == best_b["iteration"] == 9
    assert all(torch.equal(v, best_b["model"][k]) for k, v in best_a["model"].items())


def test_early_stopping_is_part_of_the_settings_and_needs_valid_videos(tiny_dataset, tmp_path):
    run = pretrain(tiny_config(tiny_dataset, max_iters=1), tmp_path / "run")
    with pytest.raises(RunError, match=r"train.early_stopping_patience: \(unset\) -> 3"):
        pretrain(tiny_config(tiny_dataset, max_iters=2, early_stopping_patience=3), run)
    import shutil

    data = tmp_path / "no-valid"
    shutil.copytree(tiny_dataset / "train", data / "train")
    with pytest.raises(DatasetError, match="early stopping needs valid/loss"):
        pretrain(tiny_config(data, early_stopping_patience=3), tmp_path / "other")
    assert not (tmp_path / "other").exists()


def with_data(config: PretrainConfig, **data) -> PretrainConfig:
    return PretrainConfig.model_validate(
        config.model_copy(update={"data": config.data.model_copy(update=data)}).to_dict()
    )


def test_a_holdout_the_dataset_lacks_is_refused_before_anything_is_written(tiny_dataset, tmp_path):
    config = with_data(tiny_config(tiny_dataset), holdout="shortstick")
    with pytest.raises(
        DatasetError,
        match=r"holdout 'shortstick' is in neither .*train nor .*valid .*"
        r"\(the dataset has: gripper, longstick\)",
    ):
        pretrain(config, tmp_path / "run")
    assert not (tmp_path / "run").exists()
    unknown = with_data(tiny_config(tiny_dataset), embodiments=["shortstick"])
    with pytest.raises(DatasetError, match=r"embodiment 'shortstick' not found .*gripper"):
        pretrain(unknown, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_a_holdout_with_valid_videos_only_is_the_cross_embodiment_setting(tmp_path):
    """A body with no training demos at all is held out and still evaluated."""
    from conftest import COLOURS, moving_square, write_video

    root = make_dataset(tmp_path / "data", train=3, valid=2)
    for i in range(2):
        write_video(
            root / "valid" / "shortstick" / str(i), moving_square(10, 24, COLOURS["shortstick"])
        )
    config = with_data(tiny_config(root, max_iters=1, eval_every=1), holdout="shortstick")
    run = pretrain(config, tmp_path / "run")
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["embodiments"] == ["gripper", "longstick"] and meta["holdout"] == "shortstick"
    assert "valid/tau_cross/shortstick" in rf.read_metrics(run)[-1]


def test_fewer_training_videos_than_a_batch_is_refused_before_anything_is_written(
    tiny_dataset, tmp_path
):
    """A batch draws videos_per_batch distinct videos from the training pool."""
    config = with_data(tiny_config(tiny_dataset), holdout="gripper", videos_per_batch=5)
    with pytest.raises(
        DatasetError,
        match=r"a batch holds data.videos_per_batch=5 distinct videos, but .*train has 4 "
        r"of \['longstick'\]",
    ):
        pretrain(config, tmp_path / "run")
    assert not (tmp_path / "run").exists()
    untrained = with_data(tiny_config(tiny_dataset, max_iters=0), videos_per_batch=9)
    assert pretrain(untrained, tmp_path / "control").is_dir()  # no batch is ever drawn


def test_start_up_input_errors_leave_no_folder(tiny_dataset, tmp_path, monkeypatch):
    import shutil

    data = tmp_path / "data"
    shutil.copytree(tiny_dataset / "train", data / "train")
    (data / "dataset.json").write_text("{not json")
    with pytest.raises(DatasetError, match="unreadable manifest"):
        pretrain(tiny_config(data), tmp_path / "run")
    assert not (tmp_path / "run").exists()
    weights = tmp_path / "resnet18-bad.pth"
    torch.save({"conv1.weight": torch.zeros(1)}, weights)
    bad = tiny_config(tiny_dataset).to_dict()
    bad["model"] = {"encoder": "resnet18", "init": "imagenet", "weights": str(weights)}
    with pytest.raises(XirlError, match="resnet18-bad.pth"):
        pretrain(PretrainConfig.model_validate(bad), tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_a_resume_past_max_iters_leaves_the_config_as_it_was(tiny_dataset, tmp_path):
    run = pretrain(tiny_config(tiny_dataset, max_iters=2, eval_videos=0), tmp_path / "run")
    before = (run / "config.yaml").read_bytes()
    with pytest.raises(RunError, match="is at iteration 2, past max_iters 1"):
        pretrain(tiny_config(tiny_dataset, max_iters=1, eval_videos=0), run)
    assert (run / "config.yaml").read_bytes() == before
