"""Smoke test of experiments/first_light.py: every stage end to end, tiny."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # the whole experiment end to end: the longest test

SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "first_light.py"


def test_first_light_runs_every_stage_and_resumes(tmp_path):
    args = [
        sys.executable, str(SCRIPT), "--root", str(tmp_path / "runs"), "--data",
        str(tmp_path / "data"), "--demos", "3", "--iters", "4", "--check-demos", "2",
        "--check-rollouts", "2", "--rewards", "tcc,env", "--seeds", "1", "--rl-steps", "96",
    ]  # fmt: skip
    first = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stdout + first.stderr
    runs = tmp_path / "runs"
    check = json.loads((runs / "reward_check.json").read_text())
    assert set(check) == {"tcc", "untrained"}
    assert check["tcc"]["demos"]["videos"] == 2
    summary = json.loads((runs / "rl_summary.json").read_text())
    assert set(summary) == {"tcc", "env"} and summary["env"]["steps"] == 96
    assert (runs / "curves.png").stat().st_size > 0
    timings = json.loads((runs / "timings.json").read_text())
    assert set(timings) == {"collect", "pretrain", "goal", "check", "rl", "report"}
    again = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert "0 RL runs to do" in again.stdout
