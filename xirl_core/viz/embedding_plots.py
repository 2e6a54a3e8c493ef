"""Embeddings of a few videos per embodiment, projected to 2-D (PCA or t-SNE).

Every frame of the first ``videos_per_embodiment`` videos of each embodiment is
embedded with the run's encoder and projected to the plane: PCA (an SVD of the centred
embeddings, components ordered by variance, signs fixed so the output is
deterministic) or t-SNE (``sklearn.manifold.TSNE``, seeded). Each embodiment has its
own colour map and each point's shade is its normalised time t / (T - 1) in its video
(light at the start, dark at the end); a video's frames are joined by a faint line. A
good XIRL encoder puts the same stage of the task at the same place for every
embodiment, so the embodiments' tracks run side by side from light to dark; the body
held out of the run's training (``data.holdout``) is marked, as it is the one whose
track tells whether the encoder carries over to a new body.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot: plots are files, there may be no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from xirl_core import run_folder as rf  # noqa: E402
from xirl_core.config.fields import EMBODIMENTS  # noqa: E402
from xirl_core.data.dataset import VideoRecord, list_videos  # noqa: E402
from xirl_core.encoder_runs import load_embedder  # noqa: E402
from xirl_core.errors import DatasetError, XirlError  # noqa: E402
from xirl_core.folder_kinds import PRETRAINING_RUN  # noqa: E402
from xirl_core.registry import Registry  # noqa: E402
from xirl_core.reward import embed_video  # noqa: E402
from xirl_core.viz.reward_plots import (  # noqa: E402
    check_figure_path,
    check_run,
    parse_device,
    save_figure,
    staged,
)

METHODS = Registry.of_names("--method", ("pca", "tsne"))
COLOUR_MAPS: tuple[str, ...] = ("Blues", "Oranges", "Greens", "Reds", "Purples", "Greys")
SHADE = (0.3, 1.0)  # colour-map range from the first frame to the last (0 is near white)
TSNE_MIN_POINTS = 4


@dataclass(frozen=True)
class Mark:
    """How an embodiment's frames are drawn: trained-on bodies, or the held-out one."""

    marker: str
    size: float
    edge: str  # "face": no edge of its own
    line: str
    zorder: int


TRAINED = Mark("o", 14, "face", "-", 1)
HELD_OUT = Mark("^", 26, "0.15", "--", 3)  # over the others


@dataclass(frozen=True)
class EmbeddedFrames:
    """Every frame's embedding with where it comes from."""

    embeddings: np.ndarray = field(repr=False)  # float32 (N, D)
    embodiment: np.ndarray = field(repr=False)  # str (N,)
    video: np.ndarray = field(repr=False)  # int (N,): index into ``videos``
    time: np.ndarray = field(repr=False)  # float (N,): t / (T - 1) in [0, 1]
    videos: tuple[str, ...] = ()  # "{embodiment}/{video_id}" of each video


def check_method(method: str) -> str:
    return METHODS.canonical(method, fold_case=True)


def pca_2d(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first two principal components of ``x`` (N, D): the projection (N, 2) and the
    fraction of the variance each explains (2,), largest first. Fewer than two components
    (D == 1 or N == 1) leave zeros in the missing column."""
    x = np.asarray(x, np.float64)
    if x.ndim != 2 or len(x) == 0:
        raise ValueError(f"expected embeddings (N, D) with N >= 1, got {x.shape}")
    centred = x - x.mean(axis=0)
    _, singular, vt = np.linalg.svd(centred, full_matrices=False)
    k = min(2, vt.shape[0])
    components = vt[:k]
    # An SVD's signs are arbitrary: make each component's largest loading positive.
    signs = np.sign(components[np.arange(k), np.abs(components).argmax(axis=1)])
    components = components * np.where(signs == 0, 1.0, signs)[:, None]
    projection = np.zeros((len(x), 2))
    projection[:, :k] = centred @ components.T
    variance = singular**2
    total = variance.sum()
    ratio = np.zeros(2)
    if total > 0:
        ratio[:k] = variance[:k] / total
    return projection, ratio


def tsne_2d(x: np.ndarray, seed: int = 0) -> np.ndarray:
    """A seeded 2-D t-SNE of ``x`` (N, D), N >= 4; perplexity min(30, (N - 1) / 3)."""
    from sklearn.manifold import TSNE  # only this method needs scikit-learn

    x = np.asarray(x, np.float64)
    if len(x) < TSNE_MIN_POINTS:
        raise XirlError(f"t-SNE needs at least {TSNE_MIN_POINTS} frames, got {len(x)}")
    perplexity = float(min(30.0, max(1.0, (len(x) - 1) / 3.0)))
    tsne = TSNE(
        n_components=2,
        perplexity=perplexity,
        init="pca" if x.shape[1] >= 2 else "random",
        random_state=seed,
    )
    return np.asarray(tsne.fit_transform(x), np.float64)


def choose_videos(
    data: Path | str,
    split: str = "valid",
    videos_per_embodiment: int = 3,
    embodiments: str | Sequence[str] | None = None,
) -> list[VideoRecord]:
    """The first ``videos_per_embodiment`` videos of each embodiment (known embodiments
    in the benchmark's order, others after by name)."""
    if videos_per_embodiment < 1:
        raise XirlError(f"--videos-per-embodiment must be at least 1, got {videos_per_embodiment}")
    if isinstance(embodiments, str):
        embodiments = [e.strip() for e in embodiments.split(",") if e.strip()] or None
    records = list_videos(Path(data), split, embodiments)
    by_emb: dict[str, list[VideoRecord]] = {}
    for record in records:
        by_emb.setdefault(record.embodiment, []).append(record)
    if not by_emb:
        raise DatasetError(f"no videos in {Path(data) / split}")
    known = {name: i for i, name in enumerate(EMBODIMENTS)}
    order = sorted(by_emb, key=lambda e: (known.get(e, len(known)), e))
    return [r for emb in order for r in by_emb[emb][:videos_per_embodiment]]


def embed_frames(
    run: Path | str, records: Sequence[VideoRecord], device: str = "cpu"
) -> EmbeddedFrames:
    """Every frame of ``records`` embedded with ``run``'s encoder."""
    embedder = load_embedder(check_run(run), parse_device(device))
    embs, emb_names, video, time = [], [], [], []
    for i, record in enumerate(records):
        e = embed_video(embedder, record.load_frames())
        n = len(e)
        embs.append(e)
        emb_names += [record.embodiment] * n
        video.append(np.full(n, i))
        time.append(np.arange(n) / max(n - 1, 1))
    return EmbeddedFrames(
        embeddings=np.concatenate(embs).astype(np.float32),
        embodiment=np.array(emb_names),
        video=np.concatenate(video),
        time=np.concatenate(time),
        videos=tuple(f"{r.embodiment}/{r.video_id}" for r in records),
    )


def project(embeddings: np.ndarray, method: str, seed: int = 0) -> tuple[np.ndarray, list[str]]:
    """The 2-D points and the two axis labels."""
    method = check_method(method)
    if method == "pca":
        points, ratio = pca_2d(embeddings)
        return points, [f"PC{i + 1} ({100 * r:.1f}% of variance)" for i, r in enumerate(ratio)]
    return tsne_2d(embeddings, seed), ["t-SNE 1", "t-SNE 2"]


def embedding_figure(
    frames: EmbeddedFrames,
    points: np.ndarray,
    axis_labels: Sequence[str],
    title: str,
    held_out: str | None = None,
) -> plt.Figure:
    """The scatter: one colour map per embodiment, shaded by time. The body the encoder
    never saw (``held_out``) is the one the figure is about: its frames are triangles
    with dark edges, drawn over the others, and the legend says so. The caller closes it."""
    fig, ax = plt.subplots(figsize=(7.0, 5.6))
    handles = []
    embodiments = list(dict.fromkeys(frames.embodiment.tolist()))
    shade = SHADE[0] + (SHADE[1] - SHADE[0]) * frames.time
    for k, emb in enumerate(embodiments):
        cmap = plt.get_cmap(COLOUR_MAPS[k % len(COLOUR_MAPS)])
        unseen = emb == held_out
        mark = HELD_OUT if unseen else TRAINED
        for v in np.unique(frames.video[frames.embodiment == emb]):
            sel = frames.video == v
            ax.plot(points[sel, 0], points[sel, 1], color=cmap(0.55), alpha=0.35, linewidth=0.8,
                    linestyle=mark.line, zorder=mark.zorder)  # fmt: skip
            ax.scatter(points[sel, 0], points[sel, 1], c=shade[sel], cmap=cmap, vmin=0, vmax=1,
                       marker=mark.marker, s=mark.size, edgecolors=mark.edge, linewidths=0.4,
                       zorder=mark.zorder + 1)  # fmt: skip
        count = len(np.unique(frames.video[frames.embodiment == emb]))
        label = f"{emb} ({count}, held out)" if unseen else f"{emb} ({count})"
        handles.append(
            Line2D(
                [],
                [],
                marker=mark.marker,
                linestyle="",
                color=cmap(0.75),
                markeredgecolor=cmap(0.75) if mark.edge == "face" else mark.edge,
                label=label,
            )  # fmt: skip
        )
    ax.legend(handles=handles, fontsize=8, loc="best", title="embodiment (videos)")
    ax.set_xlabel(axis_labels[0])
    ax.set_ylabel(axis_labels[1])
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    bar = fig.colorbar(
        ScalarMappable(norm=Normalize(0, 1), cmap=_shade_map()), ax=ax, fraction=0.04, pad=0.02
    )
    bar.set_label("time t / T in its video (light = start, dark = end)")
    fig.tight_layout()
    return fig


def plot_embeddings(
    run: Path | str,
    data: Path | str,
    out: Path | str,
    *,
    split: str = "valid",
    videos_per_embodiment: int = 3,
    method: str = "pca",
    embodiments: str | Sequence[str] | None = None,
    device: str = "cpu",
    seed: int = 0,
) -> Path:
    """Draw the embedding figure of ``run`` on ``data``'s videos into ``out``; returns it."""
    out = Path(out)
    method = check_method(method)
    check_figure_path(out)
    parse_device(device)
    run = check_run(run)
    held_out = rf.read_config(run, PRETRAINING_RUN).data.holdout
    records = choose_videos(data, split, videos_per_embodiment, embodiments)
    frames = embed_frames(run, records, device)
    points, labels = project(frames.embeddings, method, seed)
    name = "PCA" if method == "pca" else "t-SNE"
    title = f"{name} of {run.name or run}'s embeddings: {len(records)} {split} videos"
    if held_out is not None:
        title += f", {held_out} held out of training"
    fig = embedding_figure(frames, points, labels, title, held_out)
    try:
        with staged(out) as (tmp,):
            save_figure(fig, tmp, out)
    finally:
        plt.close(fig)
    return out


def _shade_map() -> matplotlib.colors.Colormap:
    grey = plt.get_cmap("Greys")
    return matplotlib.colors.ListedColormap(grey(np.linspace(SHADE[0], SHADE[1], 256)))
