"""The run figures: reward over time (and its overlay video), the nearest-neighbour
alignment video, the 2-D embedding plot; and their one-line refusals."""

from __future__ import annotations

import shlex
from pathlib import Path
from types import SimpleNamespace

import cv2
import matplotlib.pyplot as plt
import numpy as np
import pytest
import torch
from conftest import COLOURS, moving_square
from test_pretrain import tiny_config
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.config import PretrainConfig
from xirl_core.data import codec
from xirl_core.data.video_input import distinct_labels, load_video
from xirl_core.errors import DatasetError, XirlError
from xirl_core.pretrain import write_untrained_run
from xirl_core.reward import embed_goal, load_reward
from xirl_core.viz.alignment_video import nearest_neighbours, side_by_side_frames
from xirl_core.viz.embedding_plots import pca_2d, tsne_2d
from xirl_core.viz.reward_plots import (
    AXIS_RGB,
    CURVE_RGB,
    axis_decimals,
    overlay_frames,
    reward_curves,
    reward_figure,
    staged,
)

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def runs(tiny_dataset, tmp_path_factory):
    """An untrained tiny run with its goal, one without, and an mp4 demo with extras."""
    base = tmp_path_factory.mktemp("viz-run")
    config = tiny_config(tiny_dataset)
    run = write_untrained_run(config, base / "run")
    embed_goal(run)
    no_goal = write_untrained_run(config, base / "no-goal")
    clip = base / "clips" / "episode.mp4"
    clip.parent.mkdir()
    codec.write_video(clip, moving_square(10, 24, COLOURS["gripper"]))
    (base / "clips" / "episode").mkdir()
    np.save(base / "clips" / "episode" / "rewards.npy", np.arange(9, dtype=np.float32))
    return SimpleNamespace(run=run, no_goal=no_goal, data=tiny_dataset, clip=clip)


def invoke(*args):
    return CliRunner().invoke(app, ["visualize", *map(str, args)])


def count_frames(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


def is_png(path: Path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- reward ----------------------------------------------------------------------------
def test_reward_plot_draws_load_rewards_values(runs, tmp_path):
    videos = [runs.data / "train" / "longstick" / "0", runs.data / "valid" / "gripper" / "5"]
    out = tmp_path / "fig" / "reward.png"
    result = invoke("reward", *videos, "--run", runs.run, "-o", out)
    assert result.exit_code == 0, result.output
    assert is_png(out) and str(out) in result.stdout

    model = load_reward(runs.run)
    inputs = [load_video(v) for v in videos]
    curves = reward_curves(model, inputs, batch=4)  # several chunks per video
    fig = reward_figure(curves)
    try:
        learned_lines, env_lines = fig.axes[0].get_lines(), fig.axes[1].get_lines()
        assert [line.get_label() for line in learned_lines] == ["longstick/0", "gripper/5"]
        for video, curve, line, env_line in zip(
            inputs, curves, learned_lines, env_lines, strict=True
        ):
            expected = model(video.frames)
            np.testing.assert_allclose(curve.learned, expected, rtol=1e-5, atol=1e-6)
            np.testing.assert_allclose(line.get_ydata(), expected, rtol=1e-5, atol=1e-6)
            env = np.load(video.path / "rewards.npy")
            np.testing.assert_allclose(env_line.get_ydata(), np.concatenate([[0.0], env]))
    finally:
        plt.close(fig)


def test_reward_overlay_of_a_video_file_has_every_frame(runs, tmp_path):
    out, overlay = tmp_path / "reward.png", tmp_path / "overlay.mp4"
    result = invoke("reward", runs.clip, "--run", runs.run, "-o", out, "--overlay", overlay)
    assert result.exit_code == 0, result.output
    assert is_png(out) and overlay.stat().st_size > 0
    assert count_frames(overlay) == len(codec.read_video(runs.clip)) == 10
    assert str(out) in result.stdout and str(overlay) in result.stdout
    clip = load_video(runs.clip)  # extras from the folder beside the file
    assert clip.name == "episode" and clip.env_reward_per_frame().tolist() == [0, *range(9)]


def test_overlay_curve_grows_with_a_marker():
    frames = moving_square(6, 24, COLOURS["longstick"])
    drawn = list(overlay_frames(frames, np.linspace(-1, 0, 6, dtype=np.float32), min_width=96))
    assert len(drawn) == 6 and all(f.shape == drawn[0].shape for f in drawn)
    h, w = drawn[0].shape[:2]
    assert h % 2 == 0 and w % 2 == 0 and w >= 96
    panels = [f[96:] for f in drawn]  # the enlarged frame is 96 px high
    colour = np.array(CURVE_RGB)
    curve = [int((np.abs(p.astype(int) - colour).max(axis=2) < 40).sum()) for p in panels]
    assert all(a < b for a, b in zip(curve, curve[1:], strict=False))  # more curve each step


@pytest.mark.parametrize(
    ("lo", "hi", "decimals"), [(-0.62, -0.127, 2), (0.0, 5.0, 1), (1.0, 1.003, 4), (2.0, 2.0, 2)]
)
def test_overlay_axis_ends_carry_the_digits_that_tell_them_apart(lo, hi, decimals):
    assert axis_decimals(lo, hi) == decimals


def test_overlay_axis_is_labelled_left_of_it():
    frames = moving_square(4, 24, COLOURS["longstick"])
    (first, *_) = overlay_frames(frames, np.array([-0.62, -0.4, -0.2, -0.127]), min_width=96)
    panel = first[96:].astype(int)
    grey = (np.abs(panel - np.array(AXIS_RGB)).max(axis=2) < 60).sum(axis=0)
    axis = int(grey.argmax())  # the y axis is the tallest grey column
    assert axis > 20 and grey[: axis - 4].sum() > 20  # room for, and pixels of, its labels


def fps_clip(folder: Path, fps: float) -> Path:
    clip = folder / f"clip-{fps:g}.mp4"
    codec.write_video(clip, moving_square(6, 24, COLOURS["gripper"]), fps=fps)
    return clip


def test_overlay_plays_at_the_source_frame_rate_or_fps(runs, tmp_path):
    clip = fps_clip(tmp_path, 24)
    out, overlay = tmp_path / "r.png", tmp_path / "o.mp4"
    assert invoke("reward", clip, "--run", runs.run, "-o", out, "--overlay", overlay).exit_code == 0
    assert codec.video_fps(overlay) == pytest.approx(24)
    result = invoke("reward", clip, "--run", runs.run, "-o", out, "--overlay", overlay, "--fps", 5)
    assert result.exit_code == 0, result.output
    assert codec.video_fps(overlay) == pytest.approx(5)


def test_alignment_plays_at_the_query_frame_rate(runs, tmp_path):
    out = tmp_path / "a.mp4"
    for query, fps in [(fps_clip(tmp_path, 30), 30), (runs.data / "train" / "gripper" / "0", 8)]:
        result = invoke(
            "alignment", runs.run, "--query", query, "--reference", runs.clip, "-o", out
        )
        assert result.exit_code == 0, result.output
        assert codec.video_fps(out) == pytest.approx(fps)  # a frame folder: the env's rate


# -- alignment -------------------------------------------------------------------------
def test_nearest_neighbours_use_squared_euclidean():
    reference = np.array([[0.0, 0.0], [10.0, 0.0], [1.0, 1.0], [0.0, 3.0]])
    # [4, 0] has its largest dot product with [10, 0] but is nearest to [1, 1];
    # [0, 0] ties nothing; [0, 2.5] is nearest to [0, 3]; [9, 0] to [10, 0].
    query = np.array([[4.0, 0.0], [0.0, 0.0], [0.0, 2.5], [9.0, 0.0]])
    brute = ((query[:, None] - reference[None]) ** 2).sum(-1).argmin(1)
    assert nearest_neighbours(query, reference).tolist() == brute.tolist() == [2, 0, 3, 1]
    rng = np.random.default_rng(0)
    q, r = rng.normal(size=(30, 5)), rng.normal(size=(17, 5)) * rng.uniform(0.1, 3, (17, 1))
    brute = ((q[:, None] - r[None]) ** 2).sum(-1).argmin(1)
    assert nearest_neighbours(q, r).tolist() == brute.tolist()


def test_side_by_side_shows_the_matched_frame():
    query = np.zeros((3, 8, 8, 3), np.uint8)
    reference = np.stack([np.full((16, 12, 3), v, np.uint8) for v in (50, 120, 200)])
    frames = list(side_by_side_frames(query, reference, np.array([2, 0, 1]), min_height=16))
    assert len(frames) == 3
    # right panel: the reference frame at height 16 (width 12), after the query's 16 + gap
    values = [int(f[-2, 16 + 4 + 6, 0]) for f in frames]
    assert values == [200, 50, 120]


def test_alignment_video_has_one_frame_per_query_frame(runs, tmp_path):
    query = runs.data / "train" / "longstick" / "1"
    out = tmp_path / "align.mp4"
    result = invoke(
        "alignment", runs.no_goal, "--query", query, "--reference", runs.clip, "-o", out
    )
    assert result.exit_code == 0, result.output  # a run without reward.json is fine
    assert str(out) in result.stdout and out.stat().st_size > 0
    assert count_frames(out) == load_video(query).num_frames == 12


# -- embeddings ------------------------------------------------------------------------
def test_pca_orders_components_by_variance():
    rng = np.random.default_rng(0)
    basis, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    x = (rng.normal(size=(200, 6)) * np.array([5.0, 2.0, 0.5, 0.1, 0.1, 0.1])) @ basis.T + 3.0
    points, ratio = pca_2d(x)
    assert points.shape == (200, 2)
    assert ratio[0] > ratio[1] > 0 and ratio.sum() <= 1 + 1e-9
    variances = points.var(axis=0)
    assert variances[0] > variances[1]
    np.testing.assert_allclose(variances[0] / variances[1], ratio[0] / ratio[1], rtol=1e-6)
    np.testing.assert_allclose(points.mean(axis=0), 0, atol=1e-9)
    np.testing.assert_allclose(pca_2d(x)[0], points)  # signs are fixed
    assert pca_2d(x[:, :1])[0][:, 1].tolist() == [0.0] * 200  # one dimension: zero column


def test_tsne_on_a_small_input():
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal(0, 0.1, (12, 4)), rng.normal(5, 0.1, (12, 4))])
    points = tsne_2d(x, seed=0)
    assert points.shape == (24, 2) and np.isfinite(points).all()
    with pytest.raises(XirlError, match="at least 4 frames"):
        tsne_2d(x[:3])


@pytest.mark.parametrize(
    "extra",
    [[], ["--method", "tsne", "--split", "train", "--videos-per-embodiment", "2"]],
    ids=["pca", "tsne"],
)
def test_embedding_plot_is_written(runs, tmp_path, extra):
    out = tmp_path / "emb.png"
    result = invoke("embeddings", runs.run, "--data", runs.data, "-o", out, *extra)
    assert result.exit_code == 0, result.output
    assert is_png(out) and str(out) in result.stdout


def test_embedding_plot_of_some_embodiments(runs, tmp_path):
    out = tmp_path / "emb.png"
    args = ["--embodiments", "longstick", "--videos-per-embodiment", "1"]
    result = invoke("embeddings", runs.run, "--data", runs.data, "-o", out, *args)
    assert result.exit_code == 0, result.output
    assert is_png(out)


def test_embedding_plot_marks_the_held_out_body(runs, tmp_path, monkeypatch):
    from xirl_core.viz import embedding_plots

    config = tiny_config(runs.data).to_dict()
    config["data"]["holdout"] = "longstick"
    run = write_untrained_run(PretrainConfig.model_validate(config), tmp_path / "held-out")
    drawn = []

    def keep(*args):
        drawn.append(real(*args))
        return drawn[-1]

    real = embedding_plots.embedding_figure
    monkeypatch.setattr(embedding_plots, "embedding_figure", keep)
    embedding_plots.plot_embeddings(run, runs.data, tmp_path / "emb.png")
    (fig,) = drawn
    (ax,) = [a for a in fig.axes if a.get_legend() is not None]
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts == ["gripper (2)", "longstick (2, held out)"]
    assert "longstick held out of training" in ax.get_title()
    seen, held = ax.collections[:2], ax.collections[2:]  # two videos each
    assert all(c.get_zorder() > d.get_zorder() for c in held for d in seen)  # drawn on top
    triangle, dot = (len(c.get_paths()[0].vertices) for c in (held[0], seen[0]))
    assert triangle == 4 and dot > 4  # another marker


# -- inputs and refusals ---------------------------------------------------------------
def test_load_video_orders_frames_numerically(tmp_path):
    folder = tmp_path / "clip"
    folder.mkdir()
    for t in (0, 1, 2, 10, 11):
        codec.write_png(folder / f"{t}.png", np.full((4, 4, 3), t * 10, np.uint8))
    video = load_video(folder)
    assert video.frames[:, 0, 0, 0].tolist() == [0, 10, 20, 100, 110]
    assert video.env_rewards is None and video.name == "clip"
    np.save(folder / "rewards.npy", np.zeros(3, np.float32))  # 3 rewards for 5 frames
    with pytest.raises(DatasetError, match=r"expected \(4,\)"):
        load_video(folder)
    assert distinct_labels([Path("a/ok.mp4"), Path("b/ok.mp4")]) == ["a/ok", "b/ok"]


def test_staged_outputs_leave_nothing_on_failure(tmp_path):
    out = tmp_path / "x.png"
    with pytest.raises(RuntimeError), staged(out) as (tmp,):
        assert tmp.suffix == ".png" and tmp.parent == tmp_path
        tmp.write_bytes(b"half")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def bad_inputs(runs, tmp_path_factory):
    base = tmp_path_factory.mktemp("bad")
    (base / "corrupt.mp4").write_bytes(b"this is not a video" * 50)
    (base / "empty.mp4").write_bytes(b"")
    (base / "no-frames").mkdir()
    (base / "bad-frame").mkdir()
    (base / "bad-frame" / "0.png").write_bytes(b"not a png")
    (base / "not-a-run").mkdir()
    (base / "a-file").write_text("not a folder")
    (base / "folder.png").mkdir()
    return base


# (command line, a part of the one-line message)
ERROR_CASES = {
    "reward-missing-video": ("reward {bad}/nope --run {run} -o {out}/r.png", "not found"),
    "reward-corrupt-video": (
        "reward {bad}/corrupt.mp4 --run {run} -o {out}/r.png",
        "cannot open video",
    ),
    "reward-empty-video": (
        "reward {bad}/empty.mp4 --run {run} -o {out}/r.png",
        "cannot open video",
    ),
    "reward-corrupt-frame": (
        "reward {bad}/bad-frame --run {run} -o {out}/r.png",
        "cannot read image",
    ),
    "reward-no-frames": ("reward {bad}/no-frames --run {run} -o {out}/r.png", "no frames"),
    "reward-not-a-run": (
        "reward {video} --run {bad}/not-a-run -o {out}/r.png",
        "not a pretraining run",
    ),
    "reward-missing-run": (
        "reward {video} --run {bad}/nope -o {out}/r.png",
        "run folder not found",
    ),
    "reward-no-goal": ("reward {video} --run {no_goal} -o {out}/r.png", "xirl embed-goal"),
    "reward-overlay-two": (
        "reward {video} {video} --run {run} -o {out}/r.png --overlay {out}/o.mp4",
        "exactly one VIDEO",
    ),
    "reward-bad-extension": (
        "reward {video} --run {run} -o {out}/r.xyz",
        "unknown image extension",
    ),
    "reward-bad-device": (
        "reward {video} --run {run} -o {out}/r.png --device tpu",
        "unknown device",
    ),
    "reward-zero-fps": (
        "reward {video} --run {run} -o {out}/r.png --overlay {out}/o.mp4 --fps 0",
        "--fps must be above 0",
    ),
    "alignment-nan-fps": (
        "alignment {run} --query {video} --reference {video} -o {out}/a.mp4 --fps nan",
        "--fps must be above 0",
    ),
    "alignment-not-a-run": (
        "alignment {bad}/not-a-run --query {video} --reference {video} -o {out}/a.mp4",
        "not a pretraining run",
    ),
    "alignment-missing-query": (
        "alignment {run} --query {bad}/nope --reference {video} -o {out}/a.mp4",
        "not found",
    ),
    "alignment-out-under-a-file": (
        "alignment {run} --query {video} --reference {video} -o {bad}/a-file/sub/a.mp4",
        "a-file is a file, not a folder",
    ),
    "reward-out-is-a-folder": (
        "reward {video} --run {run} -o {bad}/folder.png",
        "folder.png: it is a folder",
    ),
    "alignment-corrupt-reference": (
        "alignment {run} --query {video} --reference {bad}/corrupt.mp4 -o {out}/a.mp4",
        "cannot open video",
    ),
    "embeddings-bad-method": (
        "embeddings {run} --data {data} -o {out}/e.png --method umap",
        "unknown --method 'umap'",
    ),
    "embeddings-not-a-run": (
        "embeddings {bad}/not-a-run --data {data} -o {out}/e.png",
        "not a pretraining run",
    ),
    "embeddings-missing-data": (
        "embeddings {run} --data {bad}/nope -o {out}/e.png",
        "dataset folder not found",
    ),
    "embeddings-unknown-embodiment": (
        "embeddings {run} --data {data} -o {out}/e.png --embodiments arm",
        "embodiment 'arm' not found",
    ),
}


def test_an_unwritable_folder_is_named_before_any_work(runs, tmp_path, monkeypatch):
    import tempfile

    def refused(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "TemporaryFile", refused)  # as a read-only folder does
    video = runs.data / "train" / "gripper" / "0"
    out = tmp_path / "x.mp4"
    result = invoke("alignment", runs.run, "--query", video, "--reference", video, "-o", out)
    assert result.exit_code == 1, result.output
    assert result.stderr == (
        f"error: cannot write video {out}: the folder {tmp_path} is not writable "
        "(Permission denied)\n"
    )


def test_an_empty_video_gets_our_line_only_not_ffmpegs(bad_inputs, capfd):
    """FFmpeg writes to file descriptor 2 itself, past Python's sys.stderr."""
    with pytest.raises(DatasetError, match="cannot open video"):
        codec.read_video(bad_inputs / "empty.mp4")
    assert "moov atom" not in capfd.readouterr().err


@pytest.mark.parametrize("case", sorted(ERROR_CASES))
def test_refusals_are_one_line_and_write_nothing(runs, bad_inputs, tmp_path, case):
    args, message = ERROR_CASES[case]
    out = tmp_path / "out"
    values = {
        "run": runs.run,
        "no_goal": runs.no_goal,
        "data": runs.data,
        "video": runs.data / "train" / "gripper" / "0",
        "bad": bad_inputs,
        "out": out,
    }
    quoted = {k: shlex.quote(str(v)) for k, v in values.items()}
    result = invoke(*shlex.split(args.format(**quoted)))
    assert result.exit_code == 1, result.output
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1, result.stderr
    assert message in result.stderr
    assert "Traceback" not in result.output
    assert not out.exists() or list(out.iterdir()) == []
