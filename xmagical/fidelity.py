"""Replay recordings of the original X-MAGICAL and measure how far this one drifts.

A recording is an ``.npz`` with the action sequence applied after a Demo reset, the
original's State observation after every step and a few allocentric frames (the
format is described in docs/xmagical.md, "Fidelity"). Replaying the actions here and
comparing states and pictures is the check that the physics and the renderer are the
original's; ``python -m xmagical.fidelity DIR`` prints the table docs/xmagical.md shows.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from xmagical.sweep_to_top import SweepToTopEnv

CHECKPOINTS = (10, 20, 60)


@dataclass(frozen=True)
class Replay:
    """How one recording replays: the worst state error up to each step and frame errors."""

    name: str
    embodiment: str
    state_error: np.ndarray  # [steps + 1]: max |ours - original| over the state at each step
    frame_mae: dict[int, float]  # step -> mean absolute error per pixel channel (0-255)

    def worst_until(self, step: int) -> float:
        return float(self.state_error[: step + 1].max())


def replay(path: Path) -> Replay:
    """Reset the recording's env from Demo, apply its actions, compare every state."""
    rec = np.load(path, allow_pickle=False)
    embodiment = str(rec["embodiment"])
    # The bare env: the recordings run past the registered horizons (longstick 50).
    env = SweepToTopEnv(embodiment, "state", "allo", "Demo")
    inner = env
    obs, _ = env.reset(seed=0)
    states = [obs]
    frame_steps = [int(s) for s in rec["frame_steps"]]
    res = rec["frames"].shape[1]
    frames = {}
    if 0 in frame_steps:
        frames[0] = inner.render_view("allo", res)
    for t, action in enumerate(rec["actions"], start=1):
        obs, *_ = env.step(action)
        states.append(obs)
        if t in frame_steps:
            frames[t] = inner.render_view("allo", res)
    error = np.abs(np.asarray(states, np.float64) - rec["states"].astype(np.float64)).max(axis=1)
    mae = {
        step: float(np.abs(frames[step].astype(np.int16) - ref.astype(np.int16)).mean())
        for step, ref in zip(frame_steps, rec["frames"], strict=True)
    }
    return Replay(path.stem, embodiment, error, mae)


def replay_folder(folder: Path) -> list[Replay]:
    paths = sorted(Path(folder).glob("*.npz"))
    if not paths:
        raise FileNotFoundError(f"no .npz recordings in {folder}")
    return [replay(p) for p in paths]


def table(replays: list[Replay]) -> str:
    """Per embodiment: worst state error at the checkpoints, worst frame MAE, episodes
    equal to 1e-4 over the whole recording."""
    lines = [
        "| embodiment | "
        + " | ".join(f"worst state error, {s} steps" for s in CHECKPOINTS)
        + " | worst frame MAE | equal to 1e-4 |",
        "|---" * (len(CHECKPOINTS) + 3) + "|",
    ]
    for emb in sorted({r.embodiment for r in replays}):
        rows = [r for r in replays if r.embodiment == emb]
        worst = [max(r.worst_until(s) for r in rows) for s in CHECKPOINTS]
        mae = max(max(r.frame_mae.values()) for r in rows)
        equal = sum(r.worst_until(len(r.state_error) - 1) <= 1e-4 for r in rows)
        cells = " | ".join(f"{w:.1e}" for w in worst)
        lines.append(f"| {emb} | {cells} | {mae:.2f} | {equal} of {len(rows)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m xmagical.fidelity",
        description="Replay recordings of the original X-MAGICAL and print the drift.",
    )
    parser.add_argument("folder", type=Path, help="folder of .npz recordings")
    parser.add_argument("--episodes", action="store_true", help="also print every episode")
    args = parser.parse_args(argv)
    try:
        replays = replay_folder(args.folder)
    except (OSError, KeyError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.episodes:
        for r in replays:
            steps = " ".join(f"{s}:{r.worst_until(s):.1e}" for s in CHECKPOINTS)
            frames = " ".join(f"{k}:{v:.2f}" for k, v in r.frame_mae.items())
            print(f"{r.name:32s} state {steps}  frame MAE {frames}")
    print(table(replays))
    return 0


if __name__ == "__main__":
    sys.exit(main())
