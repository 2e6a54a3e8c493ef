"""``xirl visualize curves``: seeds grouped into mean and band, one-line errors."""

from __future__ import annotations

import json

import numpy as np
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.viz.learning_curves import group_curves


def fake_run(folder, successes, every=5000):
    folder.mkdir(parents=True)
    lines = [{"step": 1000, "train/critic_loss": 0.5}]
    lines += [{"step": every * (i + 1), "eval/success": v} for i, v in enumerate(successes)]
    (folder / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in lines))
    return folder


def test_seeds_of_one_setting_become_one_curve(tmp_path):
    a = fake_run(tmp_path / "tcc-mediumstick-s0", [0.1, 0.5, 0.9])
    b = fake_run(tmp_path / "tcc-mediumstick-s1", [0.3, 0.7])  # not as far yet
    c = fake_run(tmp_path / "env-mediumstick-s0", [0.0, 0.2, 0.4])
    curves = {k.label: k for k in group_curves([a, b, c])}
    assert set(curves) == {"tcc-mediumstick", "env-mediumstick"}
    tcc = curves["tcc-mediumstick"]
    assert tcc.steps.tolist() == [5000, 10000] and tcc.success.shape == (2, 2)
    assert np.allclose(tcc.success.mean(axis=0), [0.2, 0.6])
    out = tmp_path / "figs" / "curves.png"
    result = CliRunner().invoke(
        app, ["visualize", "curves", str(a), str(b), str(c), "-o", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert out.stat().st_size > 1000 and f"wrote {out}" in result.stdout


def test_seeds_evaluated_at_different_cadences_are_matched_by_step(tmp_path):
    fast = fake_run(tmp_path / "tcc-longstick-s0", [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])  # every 5k
    slow = fake_run(tmp_path / "tcc-longstick-s1", [0.0, 0.8], every=10000)
    (curve,) = group_curves([fast, slow])
    assert curve.steps.tolist() == [10000, 20000]
    assert curve.success.tolist() == [[0.2, 0.4], [0.0, 0.8]]
    apart = fake_run(tmp_path / "env-longstick-s0", [0.5], every=7000)
    other = fake_run(tmp_path / "env-longstick-s1", [0.5], every=3000)
    result = CliRunner().invoke(
        app, ["visualize", "curves", str(apart), str(other), "-o", str(tmp_path / "c.png")]
    )
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "share no evaluation step" in errors[0]
    assert not (tmp_path / "c.png").exists()


def test_runs_without_evaluations_are_refused(tmp_path):
    empty = fake_run(tmp_path / "x-s0", [])
    for run, message in [(empty, "has no evaluation yet"), (tmp_path / "nope", "not an RL run")]:
        result = CliRunner().invoke(
            app, ["visualize", "curves", str(run), "-o", str(tmp_path / "c.png")]
        )
        errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
        assert result.exit_code == 1 and len(errors) == 1 and message in errors[0]
    assert not (tmp_path / "c.png").exists()
