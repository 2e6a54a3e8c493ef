"""A SIGINT or SIGTERM stops a training loop after its step, with a checkpoint there: an
interrupted pretraining resumes to the uninterrupted weights and an RL run loses no
step; the same signal twice interrupts at once."""

from __future__ import annotations

import json
import signal

import pytest
import torch
from conftest import tiny_rl_config
from test_pretrain import tiny_config

from xirl_cli.interrupts import terminate_as_interrupt
from xirl_core import encoder_runs
from xirl_core.pretrain import pretrain
from xirl_core.rl import train_sac
from xirl_core.rl.checkpoint import load_checkpoint
from xirl_core.run_folder import read_metrics
from xirl_core.stop_requests import stop_requests


@pytest.fixture
def sigint_default():
    """Python's own SIGINT handler, whatever the suite was started with (a background
    job's shell ignores SIGINT, and then so does stop_requests)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_the_first_signal_is_deferred_and_the_same_one_again_interrupts(sigint_default):
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    with stop_requests() as stop:
        assert not stop.requested
        signal.raise_signal(signal.SIGTERM)
        signal.raise_signal(signal.SIGINT)  # another signal: noted, no interrupt
        assert stop.signals == [signal.SIGTERM, signal.SIGINT]
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGTERM)
        with pytest.raises(KeyboardInterrupt, match="stopped by SIGTERM"):
            stop.stop()
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before


def test_an_ignored_signal_stays_ignored():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with stop_requests() as stop:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            signal.raise_signal(signal.SIGINT)
            assert not stop.requested
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


def test_an_interrupted_pretraining_saves_its_iteration_and_resumes_exactly(tiny_dataset, tmp_path):
    config = tiny_config(tiny_dataset, max_iters=8, log_every=1, checkpoint_every=100)

    def sigterm_at_3(record):
        if record.get("iter") == 3 and "train/loss" in record:
            signal.raise_signal(signal.SIGTERM)

    cut = tmp_path / "cut"
    with terminate_as_interrupt(), pytest.raises(KeyboardInterrupt):  # as the CLI runs it
        pretrain(config, cut, on_log=sigterm_at_3)
    # no periodic checkpoint before the end (every 100): this one is the signal's
    assert encoder_runs.load_checkpoint(cut)["iteration"] == 3
    assert json.loads((cut / "metadata.json").read_text())["status"] == "running"
    pretrain(config, cut)
    whole = pretrain(config, tmp_path / "whole")
    a, b = encoder_runs.load_checkpoint(whole), encoder_runs.load_checkpoint(cut)
    assert b["iteration"] == 8
    assert all(torch.equal(v, b["model"][k]) for k, v in a["model"].items())


def test_an_interrupted_rl_run_checkpoints_the_step_it_stopped_at(tmp_path):
    config = tiny_rl_config(steps=400, reward="env", checkpoint_every=200)

    def sigterm_at_300(record):
        if record["step"] == 300 and "train/updates" in record:
            signal.raise_signal(signal.SIGTERM)

    out = tmp_path / "run"
    with terminate_as_interrupt(), pytest.raises(KeyboardInterrupt):
        train_sac(config, out, on_log=sigterm_at_300)
    restored = load_checkpoint(out / "checkpoints")
    state, buffer = restored.state, restored.buffer
    assert state["progress"]["env_steps"] == 300 and buffer.size == 300  # not 200
    assert json.loads((out / "metadata.json").read_text())["finished"] is False
    train_sac(config, out)
    records = read_metrics(out)
    assert [r["step"] for r in records if "train/updates" in r] == [100, 200, 300, 400]
    state = load_checkpoint(out / "checkpoints").state
    assert state["progress"]["env_steps"] == 400 and state["agent"]["updates"] == 300
