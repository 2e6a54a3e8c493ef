"""Replays every recording of the original X-MAGICAL (action sequences from the Demo
layout with the original's states and frames) and holds ours to it: the same actions
must give the same motion and the same pictures. Skipped when the recordings are absent
(``XMAGICAL_REFS``)."""

from __future__ import annotations

import pytest
from reference_recordings import require_refs

from xmagical.fidelity import Replay, replay_folder

EQUAL, EARLY, LATE, FRAME_MAE = 1e-4, 1e-3, 0.05, 1.5


@pytest.fixture(scope="module")
def replays() -> list[Replay]:
    return replay_folder(require_refs("trajectories"))


def test_nearly_every_episode_replays_equal(replays):
    """pymunk 7 orders some multi-contact solves unlike the original's pymunk 5.6 (a
    block squeezed between the fingers or in a corner), so a few episodes may drift
    late; the rest must match to float32 over the whole recording."""
    equal = [r.name for r in replays if r.worst_until(len(r.state_error) - 1) <= EQUAL]
    assert len(equal) >= len(replays) - max(2, len(replays) // 12), [
        (r.name, r.worst_until(60)) for r in replays if r.name not in equal
    ]


def test_every_episode_stays_close(replays):
    for r in replays:
        assert r.worst_until(20) <= EARLY, (r.name, r.worst_until(20))
        assert r.worst_until(len(r.state_error) - 1) <= LATE, r.name


def test_frames_look_the_same(replays):
    for r in replays:
        assert max(r.frame_mae.values()) <= FRAME_MAE, (r.name, r.frame_mae)


def test_a_changed_model_is_caught(replays, monkeypatch):
    """The check has teeth: without the eyes' springs' pull the sticks drift."""
    import xmagical.embodiments as embodiments

    monkeypatch.setattr(embodiments, "EYE_STIFFNESS", 0.0)
    drifted = replay_folder(require_refs("trajectories"))
    spins = [r for r in drifted if "spin" in r.name and r.embodiment != "longstick"]
    assert spins and all(r.worst_until(60) > EQUAL for r in spins)
