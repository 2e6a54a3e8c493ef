"""``xirl visualize curves``: seeds grouped into mean and band, one-line errors."""

from __future__ import annotations

import json

import matplotlib.pyplot as plt
import numpy as np
import pytest
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.viz.learning_curves import Curve, curves_figure, group_curves
from xirl_core.viz.style import PALETTE, format_steps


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


def curve(label, seeds, steps=(50_000, 100_000, 150_000)):
    return Curve(label, np.array(steps), np.full((seeds, len(steps)), 0.5))


@pytest.mark.parametrize(
    ("value", "text"),
    [(0, "0"), (500, "500"), (2500, "2.5k"), (50_000, "50k"), (100_000, "100k"),
     (1_500_000, "1.5M"), (2_000_000, "2M")],
)  # fmt: skip
def test_step_ticks_read_50k(value, text):
    assert format_steps(value) == text


def test_panels_share_one_legend_outside_them():
    panels = {"held-out a": [curve("tcc", 3), curve("env", 3)], "held-out b": [curve("tcc", 3)]}
    fig = curves_figure(panels, "a title")
    try:
        assert all(ax.get_legend() is None for ax in fig.axes)
        (legend,) = fig.legends
        assert [t.get_text() for t in legend.get_texts()] == ["tcc", "env"]
        assert legend.get_title().get_text() == "mean ± std over 3 seeds"
        fig.canvas.draw()
        assert legend.get_window_extent().y1 < min(ax.get_window_extent().y0 for ax in fig.axes)
        ticks = [t.get_text() for t in fig.axes[0].get_xticklabels() if t.get_text()]
        assert "100k" in ticks and not any("000" in t for t in ticks)
        # the same setting keeps its colour in every panel; settings differ in colour and dash
        tcc_a, env_a = fig.axes[0].get_lines()
        (tcc_b,) = fig.axes[1].get_lines()
        assert tcc_a.get_color() == tcc_b.get_color() == PALETTE[0]
        assert env_a.get_color() != tcc_a.get_color()
        assert env_a.get_linestyle() != tcc_a.get_linestyle()
        assert all(len(line.get_markevery()) == 1 for line in (tcc_a, env_a))  # the end only
    finally:
        plt.close(fig)


def test_identical_lines_stay_visible():
    fig = curves_figure({"": [curve("a", 2), curve("b", 2)]})
    try:
        below, above = fig.axes[0].get_lines()
        assert above.get_zorder() > below.get_zorder()
        assert above.get_linewidth() < below.get_linewidth()  # the one below shows at its sides
        assert above.get_linestyle() != "-"  # and through its gaps
        assert above.get_markersize() < below.get_markersize()
    finally:
        plt.close(fig)


def test_uneven_seed_counts_are_named_per_line():
    fig = curves_figure({"x": [curve("tcc", 3), curve("env", 1)], "y": [curve("tcc", 2)]})
    try:
        (legend,) = fig.legends
        assert [t.get_text() for t in legend.get_texts()] == ["tcc (2-3 seeds)", "env (1 seed)"]
    finally:
        plt.close(fig)


def test_a_legend_of_long_names_wraps_into_the_figure():
    names = [f"untrained-mediumstick-variant{i}" for i in range(5)]
    fig = curves_figure({"": [curve(n, 2) for n in names]})
    try:
        fig.canvas.draw()
        (legend,) = fig.legends
        box = legend.get_window_extent()
        assert box.x0 >= 0 and box.x1 <= fig.bbox.width
    finally:
        plt.close(fig)


def test_a_long_title_over_one_panel_wraps_into_the_figure():
    title = "Cross-embodiment RL: eval success on each body held out from pretraining (sweep x)"
    fig = curves_figure({"held-out mediumstick": [curve("a", 2)]}, title=title)
    try:
        fig.canvas.draw()
        box = fig._suptitle.get_window_extent()
        assert box.x0 >= 0 and box.x1 <= fig.bbox.width
        assert fig.get_suptitle().replace("\n", " ") == title  # wrapped, not cut
    finally:
        plt.close(fig)


def test_report_and_visualize_curves_use_one_y_label():
    single = curves_figure({"": [curve("a", 2)]})
    panels = curves_figure({"x": [curve("a", 2)], "y": [curve("a", 2)]})
    try:
        assert single.axes[0].get_ylabel() == panels.axes[0].get_ylabel()
        assert panels.axes[1].get_ylabel() == ""  # shared axis: named once
    finally:
        plt.close(single)
        plt.close(panels)
