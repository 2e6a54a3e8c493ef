"""Kendall's tau and cycle consistency of embeddings that align videos in time."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from xirl_core.errors import XirlError
from xirl_core.evaluation.alignment import (
    AlignmentScores,
    _triple,
    alignment_scores,
    cycle_consistency,
    kendall_tau,
)


def linear(frames: int, dims: int = 4) -> np.ndarray:
    """Embeddings that move along one direction at the video's own speed: time in [0, 1]."""
    t = np.linspace(0.0, 1.0, frames)[:, None]
    direction = np.arange(1, dims + 1, dtype=np.float64)
    return t * direction / np.linalg.norm(direction)


def random_videos(count: int, frames: int, dims: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.normal(size=(frames, dims)) for _ in range(count)]


def test_identical_videos_align_perfectly():
    video = random_videos(1, 40, 8, seed=0)[0]
    tau, pairs, undefined = kendall_tau([video, video.copy(), video.copy()])
    assert (tau, pairs, undefined) == (pytest.approx(1.0), 6, 0)
    assert cycle_consistency([video, video.copy()]) == 1.0
    assert cycle_consistency([video, video.copy(), video.copy()], ways=3) == 1.0


def test_a_time_reversed_copy_scores_minus_one_but_still_cycles():
    video = linear(31)  # 30 steps: stride 3 keeps the same frames forwards and backwards
    tau, pairs, undefined = kendall_tau([video, video[::-1]])
    assert (tau, pairs, undefined) == (pytest.approx(-1.0), 2, 0)
    assert cycle_consistency([video, video[::-1]]) == 1.0  # there and back undoes the flip


def test_a_hand_made_pair_with_one_swap_gives_one_third():
    # Strided frames (0, 3, 6) hold 0, 1, 2 in the query and 0, 2, 1 in the reference, so
    # the neighbours are [0, 2, 1]: 2 concordant and 1 discordant pair of 3, tau = 1/3.
    # The skipped frames (1, 2, 4, ...) would change the neighbours if they were used.
    query = np.array([0, 9, 9, 1, 9, 9, 2, 9, 9], dtype=np.float64)[:, None]
    reference = np.array([0, 1, 1, 2, 0, 0, 1, 5, 5], dtype=np.float64)[:, None]
    tau, pairs, undefined = kendall_tau([query], [reference], stride=3)
    assert (tau, pairs, undefined) == (pytest.approx(1 / 3), 1, 0)
    tau_all_frames, _, _ = kendall_tau([query], [reference], stride=1)
    assert tau_all_frames != pytest.approx(1 / 3)


def test_videos_of_different_lengths_with_linear_embeddings_align():
    videos = [linear(n) for n in (30, 45, 60, 90, 150)]
    tau, pairs, undefined = kendall_tau(videos)
    assert pairs == 20 and undefined == 0
    assert tau > 0.95  # < 1 only by the ties of a long video mapped onto a short one
    # Lengths within a factor 2: a round trip is off by at most ratio / 2 <= 1 frame.
    close = [linear(n) for n in (40, 50, 60, 70, 80)]
    assert cycle_consistency(close) == 1.0
    assert cycle_consistency(close, ways=3) == 1.0
    # 150 -> 30 -> 150 frames cannot come back within 1 frame: the metric says so.
    assert cycle_consistency([linear(150), linear(30)]) < 0.9


def test_random_embeddings_give_tau_near_zero_and_poor_cycles():
    videos = random_videos(20, 60, 8, seed=1)
    tau, pairs, _ = kendall_tau(videos)
    assert pairs == 380
    assert abs(tau) < 0.2
    assert cycle_consistency(videos, ways=3, max_tuples=200) < 0.5
    assert cycle_consistency(videos, ways=2) < 0.5


def test_across_sets_aligned_gives_one_and_reversed_references_minus_one():
    queries = [linear(n) for n in (40, 50)]
    references = [linear(n) for n in (45, 60, 75)]
    tau, pairs, undefined = kendall_tau(queries, references, stride=1)
    assert (pairs, undefined) == (6, 0)
    assert tau > 0.95
    reversed_tau, _, _ = kendall_tau(queries, [r[::-1] for r in references], stride=1)
    assert reversed_tau < -0.95
    assert cycle_consistency(queries, references) == 1.0
    assert cycle_consistency(queries, references, ways=3) == 1.0


def test_exact_one_and_minus_one_across_sets_of_equal_lengths():
    queries = [linear(31), linear(31) * 0.99]
    references = [linear(31)]
    assert kendall_tau(queries, references)[0] == pytest.approx(1.0)
    assert kendall_tau(queries, [references[0][::-1]])[0] == pytest.approx(-1.0)


def test_an_undefined_pair_is_counted_and_scored_zero():
    constant = np.ones((30, 4))
    videos = [linear(30), linear(30), constant]
    tau, pairs, undefined = kendall_tau(videos)
    # 6 ordered pairs; the 4 that touch the constant video map every frame to one
    # neighbour (tau undefined, scored 0), the 2 between linear videos score 1.
    assert (pairs, undefined) == (6, 4)
    assert tau == pytest.approx(2 / 6)
    assert not math.isnan(tau)


def test_alignment_scores_bundles_the_metrics_and_serialises():
    videos = [linear(n) for n in (40, 45, 50)]
    scores = alignment_scores(videos)
    assert isinstance(scores, AlignmentScores)
    assert scores.num_pairs == 6 and scores.undefined_tau_pairs == 0
    assert scores.kendall_tau > 0.95
    assert scores.cycle_2way == 1.0 and scores.cycle_3way == 1.0
    assert json.loads(json.dumps(scores.to_dict())) == scores.to_dict()


def test_two_videos_have_no_triples_so_3way_is_nan_or_refused():
    videos = [linear(20), linear(25)]
    scores = alignment_scores(videos)
    assert math.isnan(scores.cycle_3way) and scores.to_dict()["cycle_3way"] is None
    assert scores.cycle_2way == 1.0
    with pytest.raises(XirlError, match="3 queries"):
        cycle_consistency(videos, ways=3)
    with pytest.raises(XirlError, match="2 references"):
        cycle_consistency([linear(20)], [linear(20)], ways=3)


def test_the_triple_cap_is_seeded():
    videos = random_videos(12, 30, 4, seed=2)  # 1320 triples, more than the cap
    first = cycle_consistency(videos, ways=3, max_tuples=50, seed=3)
    assert cycle_consistency(videos, ways=3, max_tuples=50, seed=3) == first
    others = {cycle_consistency(videos, ways=3, max_tuples=50, seed=s) for s in range(4, 8)}
    assert others != {first}


@pytest.mark.parametrize("num_q,num_r", [(5, 0), (4, 3), (1, 2)])
def test_triples_are_decoded_without_repeats(num_q, num_r):
    if num_r == 0:
        expected = set(itertools.permutations(range(num_q), 3))
    else:
        refs = range(num_q, num_q + num_r)
        expected = {(a, b, c) for a in range(num_q) for b, c in itertools.permutations(refs, 2)}
    decoded = [_triple(i, num_q, num_r) for i in range(len(expected))]
    assert len(set(decoded)) == len(decoded) and set(decoded) == expected


@pytest.mark.parametrize(
    "queries,references,match",
    [
        ([linear(10)], None, "at least 2 videos"),
        ([linear(10), np.zeros((0, 4))], None, r"queries\[1\]: empty video"),
        ([linear(10), linear(10, dims=3)], None, "different embedding sizes"),
        ([linear(10)], [linear(10, dims=2)], "different embedding sizes"),
        ([linear(10), np.zeros(10)], None, r"queries\[1\]: shape \(10,\)"),
        ([linear(10)], [np.zeros((2, 3, 4))], r"references\[0\]: shape"),
        (linear(10), None, "one array of shape"),
        ([linear(10)], [], "references: need at least 1"),
        ([linear(10), np.full((5, 4), np.nan)], None, "nan or inf"),
    ],
)
def test_bad_inputs_raise_one_line_errors(queries, references, match):
    for call in (kendall_tau, cycle_consistency, alignment_scores):
        with pytest.raises(XirlError, match=match) as info:
            call(queries, references)
        assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"ways": 4}, "ways must be 2 or 3"),
        ({"tolerance": -1}, "tolerance must be"),
        ({"stride": 0}, "stride must be"),
        ({"max_tuples": 0}, "max_tuples must be"),
    ],
)
def test_bad_settings_raise(kwargs, match):
    with pytest.raises(XirlError, match=match):
        cycle_consistency([linear(10), linear(10)], **kwargs)
