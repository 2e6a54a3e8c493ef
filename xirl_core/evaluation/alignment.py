"""How well an encoder's embeddings align videos in time: Kendall's tau and cycle consistency.

A good XIRL encoder maps the same stage of a task to the same place in embedding space,
whatever the embodiment and speed of the video. Two metrics measure that without labels:

* **Kendall's tau** (stride 3 by default): every ``stride``-th frame of video ``i`` is sent
  to its nearest neighbour among the equally strided frames of video ``j``; tau is the rank
  correlation between the frames' order and their neighbours' indices. 1 means the
  neighbours advance in step with time, -1 that they run backwards, ~0 that they are random.
* **Cycle consistency** (2-way or 3-way, stride 1 by default): frame ``t`` of ``i`` goes to
  its nearest neighbour in ``j`` (and on to ``k`` for 3-way) and back to its nearest
  neighbour in ``i``; the score is the fraction of frames that come back within
  ``tolerance`` frames of ``t``.

Both are averaged over ordered pairs (or triples) of videos, each pair weighing the same
whatever its length. Two settings:

* **within one set** (``references=None``): all ordered pairs ``(i, j)``, ``i != j``, of
  the queries, and for 3-way all ordered triples of distinct queries;
* **across two sets**: every query ``a`` against every reference ``b``; 3-way cycles go
  ``a -> b -> b' -> a`` with ``b != b'`` both references, so that the cycle starts and ends
  in the query set, crosses between the sets twice and needs only one query video.

Nearest neighbours use the squared euclidean distance ``|a|^2 + |b|^2 - 2 a.b`` computed
as one matrix product per pair (``|a|^2`` is dropped: it is constant along each row, so it
does not change the argmin); ties go to the lowest frame index. The neighbours of each
ordered pair are computed once and shared by the 2-way and 3-way cycles.

Kendall's tau is ``scipy.stats.kendalltau`` (tau-b, which handles the ties that repeated
neighbours make). It is undefined when the neighbour indices are all the same (a
constant or collapsed video) or when a strided video has a single frame; the reference
implementation then yields nan and its mean becomes nan. Here such a pair **counts as 0**
(no evidence of alignment either way) so that the mean stays a number, and the number of
undefined pairs is returned beside it so that a collapsed encoder is still visible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

from xirl_core.errors import XirlError

Video = np.ndarray  # float [T, D], every frame of one video


@dataclass(frozen=True)
class AlignmentScores:
    """The alignment metrics of one set of embeddings (or of queries against references).

    ``cycle_3way`` is nan when there are too few videos to form a triple (fewer than three
    within one set, fewer than two references across sets); ``to_dict`` writes it as None.
    """

    kendall_tau: float  # mean over pairs, undefined pairs counted as 0; in [-1, 1]
    cycle_2way: float  # mean fraction of frames that cycle back, in [0, 1]
    cycle_3way: float  # same for 3-way cycles (nan when no triple exists)
    num_pairs: int  # ordered pairs that Kendall's tau averaged over
    undefined_tau_pairs: int  # pairs whose tau was undefined (scored 0)

    def to_dict(self) -> dict[str, float | int | None]:
        """Plain, JSON-safe values: nan becomes None (strict JSON has no NaN)."""
        out: dict[str, float | int | None] = {}
        for key, value in asdict(self).items():
            if isinstance(value, float):
                out[key] = None if math.isnan(value) else float(value)
            else:
                out[key] = int(value)
        return out


def _check_videos(videos: Sequence[np.ndarray], name: str) -> list[np.ndarray]:
    """The videos as float64 [T, D] arrays, or a one-line XirlError naming the bad one."""
    if isinstance(videos, np.ndarray) and videos.ndim == 2:
        raise XirlError(f"{name}: got one array of shape {videos.shape}; expected a list of videos")
    out = []
    for index, video in enumerate(videos):
        try:
            array = np.asarray(video, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise XirlError(f"{name}[{index}]: not a numeric array ({err})") from None
        if array.ndim != 2:
            raise XirlError(f"{name}[{index}]: shape {array.shape}, expected (frames, dims)")
        if array.shape[0] == 0:
            raise XirlError(f"{name}[{index}]: empty video (0 frames)")
        if array.shape[1] == 0:
            raise XirlError(f"{name}[{index}]: embeddings have 0 dimensions")
        if not np.isfinite(array).all():
            raise XirlError(f"{name}[{index}]: embeddings contain nan or inf")
        out.append(array)
    return out


def _check_int(value: int, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise XirlError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


class _Neighbours:
    """Nearest-neighbour indices between strided videos, computed once per ordered pair.

    Videos are numbered queries first, then references. ``nn(i, j)[t]`` is the index (in
    strided frames) of the strided frame of ``j`` nearest to strided frame ``t`` of ``i``.
    """

    def __init__(self, videos: list[np.ndarray], stride: int) -> None:
        self.videos = [np.ascontiguousarray(v[::stride]) for v in videos]
        self.sq_norms = [np.einsum("td,td->t", v, v) for v in self.videos]
        self._cache: dict[tuple[int, int], np.ndarray] = {}

    def nn(self, i: int, j: int) -> np.ndarray:
        key = (i, j)
        found = self._cache.get(key)
        if found is None:
            # |a|^2 is constant along a row and cannot move the argmin, so it is left out.
            dist = self.sq_norms[j][None, :] - 2.0 * (self.videos[i] @ self.videos[j].T)
            found = np.argmin(dist, axis=1)
            self._cache[key] = found
        return found


def _prepare(
    queries: Sequence[np.ndarray], references: Sequence[np.ndarray] | None
) -> tuple[list[np.ndarray], int, int]:
    """Checked videos (queries then references), the number of queries and of references.

    ``references=None`` means within the queries: then at least two are needed.
    """
    qs = _check_videos(queries, "queries")
    if references is None:
        if len(qs) < 2:
            raise XirlError(f"queries: need at least 2 videos to align, got {len(qs)}")
        rs: list[np.ndarray] = []
    else:
        rs = _check_videos(references, "references")
        if not qs:
            raise XirlError("queries: need at least 1 video, got 0")
        if not rs:
            raise XirlError("references: need at least 1 video, got 0")
    dims = {v.shape[1] for v in qs + rs}
    if len(dims) > 1:
        raise XirlError(f"videos have different embedding sizes: {sorted(dims)}")
    return qs + rs, len(qs), len(rs)


def _pairs(num_q: int, num_r: int) -> list[tuple[int, int]]:
    """Ordered (source, target) pairs: distinct queries, or each query with each reference."""
    if num_r == 0:
        return [(i, j) for i in range(num_q) for j in range(num_q) if i != j]
    return [(a, num_q + b) for a in range(num_q) for b in range(num_r)]


def _num_triples(num_q: int, num_r: int) -> int:
    if num_r == 0:
        return num_q * (num_q - 1) * (num_q - 2)
    return num_q * num_r * (num_r - 1)


def _triple(index: int, num_q: int, num_r: int) -> tuple[int, int, int]:
    """The ``index``-th triple in lexicographic order, without listing all of them."""
    if num_r == 0:
        i, rest = divmod(index, (num_q - 1) * (num_q - 2))
        j, k = divmod(rest, num_q - 2)
        j += j >= i
        for taken in sorted((i, j)):  # skip i and j, in increasing order
            k += k >= taken
        return i, j, k
    a, rest = divmod(index, num_r * (num_r - 1))
    b, c = divmod(rest, num_r - 1)
    c += c >= b
    return a, num_q + b, num_q + c


def _triples(num_q: int, num_r: int, max_tuples: int, seed: int) -> list[tuple[int, int, int]]:
    """All triples, or ``max_tuples`` of them drawn without replacement by a seeded Generator."""
    total = _num_triples(num_q, num_r)
    if total <= max_tuples:
        chosen = np.arange(total)
    else:
        chosen = np.sort(np.random.default_rng(seed).choice(total, size=max_tuples, replace=False))
    return [_triple(int(index), num_q, num_r) for index in chosen]


def _tau(nn: np.ndarray) -> float:
    """Kendall's tau-b of frame order against neighbour indices; nan where undefined."""
    if nn.size < 2 or nn.min() == nn.max():
        return math.nan  # a constant side: tau-b divides by zero
    tau, _ = stats.kendalltau(np.arange(nn.size), nn)
    return float(tau)


def _kendall(neighbours: _Neighbours, pairs: list[tuple[int, int]]) -> tuple[float, int]:
    taus = np.array([_tau(neighbours.nn(i, j)) for i, j in pairs])
    undefined = np.isnan(taus)
    return float(np.where(undefined, 0.0, taus).mean()), int(undefined.sum())


def _cycle(neighbours: _Neighbours, tuples: list[tuple[int, ...]], tolerance: int) -> float:
    scores = []
    for videos in tuples:
        start = np.arange(neighbours.videos[videos[0]].shape[0])
        position = start
        for src, dst in zip(videos, videos[1:] + videos[:1], strict=True):
            position = neighbours.nn(src, dst)[position]
        scores.append(np.mean(np.abs(position - start) <= tolerance))
    return float(np.mean(scores))


def kendall_tau(
    queries: Sequence[np.ndarray],
    references: Sequence[np.ndarray] | None = None,
    stride: int = 3,
) -> tuple[float, int, int]:
    """Mean Kendall's tau of nearest-neighbour alignment: (tau, pairs, undefined pairs).

    Args:
        queries: per-video embeddings, each float [T_i, D] of all the video's frames.
        references: None to align the queries with each other (ordered pairs ``i != j``),
            or a second set to align every query against every reference.
        stride: both videos of a pair keep frames 0, stride, 2*stride, ... (3 as in XIRL:
            neighbouring frames are near duplicates and only add ties).

    Returns:
        The mean tau in [-1, 1] with undefined pairs counted as 0, the number of ordered
        pairs averaged over, and how many of them had an undefined tau.
    """
    stride = _check_int(stride, "stride", 1)
    videos, num_q, num_r = _prepare(queries, references)
    pairs = _pairs(num_q, num_r)
    tau, undefined = _kendall(_Neighbours(videos, stride), pairs)
    return tau, len(pairs), undefined


def cycle_consistency(
    queries: Sequence[np.ndarray],
    references: Sequence[np.ndarray] | None = None,
    ways: int = 2,
    tolerance: int = 1,
    stride: int = 1,
    max_tuples: int = 500,
    seed: int = 0,
) -> float:
    """Mean fraction of frames whose nearest-neighbour cycle returns within ``tolerance``.

    Args:
        queries, references: as in :func:`kendall_tau`. Within one set, 2-way cycles run
            over all ordered pairs ``i -> j -> i`` and 3-way over ordered triples of distinct
            videos ``i -> j -> k -> i``; across sets they run ``a -> b -> a`` and
            ``a -> b -> b' -> a`` (``b != b'`` references), so 3-way needs 2 references.
        ways: 2 or 3 videos in the cycle.
        tolerance: how many (strided) frames from its start a frame may come back and still
            count; 1 forgives the off-by-one of neighbouring near-duplicate frames.
        stride: frames kept per video (1 = all); tolerance is in strided frames.
        max_tuples: cap on the number of 3-way triples, which grow as the cube of the number
            of videos; 2-way cycles always use every pair (as cheap as Kendall's tau).
        seed: seeds the numpy Generator that picks the triples when there are more than
            ``max_tuples`` (all triples are used, and the seed is moot, otherwise).

    Returns:
        A score in [0, 1], each pair or triple weighing the same.
    """
    if ways not in (2, 3) or isinstance(ways, bool):
        raise XirlError(f"ways must be 2 or 3, got {ways!r}")
    tolerance = _check_int(tolerance, "tolerance", 0)
    stride = _check_int(stride, "stride", 1)
    max_tuples = _check_int(max_tuples, "max_tuples", 1)
    videos, num_q, num_r = _prepare(queries, references)
    if ways == 3 and _num_triples(num_q, num_r) == 0:
        need = "3 queries" if num_r == 0 else "2 references"
        raise XirlError(f"3-way cycles need at least {need}, got {num_q} and {num_r}")
    neighbours = _Neighbours(videos, stride)
    if ways == 2:
        tuples: list[tuple[int, ...]] = list(_pairs(num_q, num_r))
    else:
        tuples = list(_triples(num_q, num_r, max_tuples, seed))
    return _cycle(neighbours, tuples, tolerance)


def alignment_scores(
    queries: Sequence[np.ndarray],
    references: Sequence[np.ndarray] | None = None,
    *,
    stride: int = 3,
    tolerance: int = 1,
    max_tuples: int = 500,
    seed: int = 0,
    cycle_stride: int = 1,
) -> AlignmentScores:
    """Kendall's tau (at ``stride``) and 2- and 3-way cycle consistency (at ``cycle_stride``).

    The arguments are those of :func:`kendall_tau` and :func:`cycle_consistency`; the two
    cycle scores share one set of nearest neighbours. ``cycle_3way`` is nan where no
    triple exists (2 videos within a set, or 1 reference) rather than failing the rest.
    """
    stride = _check_int(stride, "stride", 1)
    cycle_stride = _check_int(cycle_stride, "cycle_stride", 1)
    tolerance = _check_int(tolerance, "tolerance", 0)
    max_tuples = _check_int(max_tuples, "max_tuples", 1)
    videos, num_q, num_r = _prepare(queries, references)
    pairs = _pairs(num_q, num_r)
    tau, undefined = _kendall(_Neighbours(videos, stride), pairs)
    cycles = _Neighbours(videos, cycle_stride)
    two_way = _cycle(cycles, list(pairs), tolerance)
    triples = _triples(num_q, num_r, max_tuples, seed) if _num_triples(num_q, num_r) else []
    three_way = _cycle(cycles, list(triples), tolerance) if triples else math.nan
    return AlignmentScores(
        kendall_tau=tau,
        cycle_2way=two_way,
        cycle_3way=three_way,
        num_pairs=len(pairs),
        undefined_tau_pairs=undefined,
    )
