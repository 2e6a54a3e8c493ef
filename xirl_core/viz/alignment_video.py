"""A nearest-neighbour alignment video: each query frame beside its match in a reference.

Every frame of both videos is embedded with the run's encoder (``embed_video``); each
query frame is matched to the reference frame nearest to it in squared euclidean
distance (ties to the lowest index). The video shows query frame | matched reference
frame at one height, each labelled with its frame index. A good encoder makes the
reference advance in step with the query, whatever the two embodiments.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from xirl_core.data.video_input import load_video
from xirl_core.encoder_runs import load_embedder
from xirl_core.reward import embed_video
from xirl_core.viz.reward_plots import (
    check_fps,
    check_run,
    check_video_path,
    parse_device,
    staged,
    write_video_file,
)

MIN_HEIGHT = 160  # small frames are enlarged (nearest) so the labels stay legible
GAP = 4
FONT = cv2.FONT_HERSHEY_SIMPLEX
TEXT_RGB = (235, 235, 235)


def nearest_neighbours(query: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """For each row of ``query`` (Nq, D) the index of the nearest row of ``reference``
    (Nr, D) in squared euclidean distance: int64 (Nq,), ties to the lowest index."""
    q = np.asarray(query, np.float64)
    r = np.asarray(reference, np.float64)
    if q.ndim != 2 or r.ndim != 2 or q.shape[1] != r.shape[1] or len(r) == 0:
        raise ValueError(f"cannot match embeddings of shapes {q.shape} and {r.shape}")
    # |q - r|^2 = |q|^2 + |r|^2 - 2 q.r; |q|^2 is the same along a row: it cannot move the argmin.
    distances = (r * r).sum(axis=1)[None, :] - 2.0 * (q @ r.T)
    return distances.argmin(axis=1).astype(np.int64)


def _resize_to_height(frame: np.ndarray, height: int) -> np.ndarray:
    h, w = frame.shape[:2]
    if h == height:
        return frame
    width = max(1, round(w * height / h))
    interpolation = cv2.INTER_NEAREST if height > h else cv2.INTER_AREA
    return cv2.resize(frame, (width, height), interpolation=interpolation)


def side_by_side_frames(
    query: np.ndarray, reference: np.ndarray, matches: np.ndarray, min_height: int = MIN_HEIGHT
) -> Iterator[np.ndarray]:
    """query frame t | reference frame matches[t], one height, under a strip of labels."""
    if len(matches) != len(query):
        raise ValueError(f"{len(matches)} matches for {len(query)} query frames")
    height = query.shape[1] * max(1, math.ceil(min_height / query.shape[1]))
    font_scale = max(0.4, height / 400)
    strip = int(round(26 * font_scale / 0.4))
    for t, j in enumerate(matches):
        left = _resize_to_height(query[t], height)
        right = _resize_to_height(reference[int(j)], height)
        width = left.shape[1] + GAP + right.shape[1]
        out_w, out_h = width + width % 2, height + strip + (height + strip) % 2
        canvas = np.full((out_h, out_w, 3), 20, np.uint8)
        canvas[strip : strip + height, : left.shape[1]] = left
        x_right = left.shape[1] + GAP
        canvas[strip : strip + height, x_right : x_right + right.shape[1]] = right
        base = strip - max(4, strip // 4)
        cv2.putText(
            canvas,
            f"query {t}/{len(query) - 1}",
            (4, base),
            FONT,
            font_scale,
            TEXT_RGB,
            1,
            cv2.LINE_AA,
        )
        cv2.putText(
            canvas,
            f"reference {int(j)}/{len(reference) - 1}",
            (x_right + 4, base),
            FONT,
            font_scale,
            TEXT_RGB,
            1,
            cv2.LINE_AA,
        )
        yield canvas


def write_alignment_video(
    run: Path | str,
    query: Path | str,
    reference: Path | str,
    out: Path | str,
    *,
    device: str = "cpu",
    fps: float | None = None,
) -> Path:
    """Embed both videos with ``run``'s encoder, match each query frame to its nearest
    reference frame and write the side-by-side video to ``out``; returns ``out``.
    One frame per query frame, at ``fps`` or else the query's own rate (the video
    plays as long as the query)."""
    out = Path(out)
    check_video_path(out)
    check_fps(fps)
    torch_device = parse_device(device)
    run = check_run(run)
    query_video, reference_video = load_video(query), load_video(reference)
    embedder = load_embedder(run, torch_device)
    matches = nearest_neighbours(
        embed_video(embedder, query_video.frames), embed_video(embedder, reference_video.frames)
    )
    frames = side_by_side_frames(query_video.frames, reference_video.frames, matches)
    with staged(out) as (tmp,):
        write_video_file(tmp, out, frames, fps if fps is not None else query_video.frame_rate)
    return out
