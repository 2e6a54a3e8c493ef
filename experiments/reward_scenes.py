"""What does a learned reward pay for? Scenes placed by hand, and where RL policies stop.

A plateau in RL success is either the learner's or the reward's: if the reward is
already near its maximum in the states a stuck policy reaches, no learner will go on.
This script asks the reward directly. For each embodiment it places the three blocks
and the robot by hand (two blocks in the goal and the third left behind, all three
in, the robot fetching the third...), renders the scene at the resolution the reward
model asks for, and prints the learned reward beside the env's own score; it writes
the scenes as one image, a row per embodiment. ``--videos`` adds the last frame of RL
evaluation videos (128 px renders, resized to the reward's resolution: within about
0.05 of a native render in the scenes we compared).

    python experiments/reward_scenes.py --run runs/quality/tcc-holdout-mediumstick \
        -o docs/results-mediumstick-scenes.png \
        --videos "runs/rl-science/tcc-mediumstick-s*/videos/step_0250000_ep*.mp4"

Several ``--run``s (one encoder per algorithm, say) print a table each and then, with
``--body``, one table of that body's scenes, a column per run:

    python experiments/reward_scenes.py -o scenes.png --body longstick \
        --run sweeps/cpu-full/pretrain/tcc-holdout-longstick-44e93942 \
        --run sweeps/cpu-full/pretrain/tcn-holdout-longstick-9dd2cddd
"""

from __future__ import annotations

import argparse
import glob
from pathlib import Path

import cv2
import numpy as np
import torch

import xmagical
from xirl_core.reward import load_reward

EMBODIMENTS = xmagical.EMBODIMENT_NAMES
LEFT_BEHIND = (-0.8, 0.0)  # the third block, where a layout starts it (y 0, x -0.8)
GOAL_Y = 0.96  # the goal zone's centre line

# name -> (three block positions, robot (x, y, angle)); angle 0 faces the goal.
SCENES: dict[str, tuple[list[tuple[float, float]], tuple[float, float, float]]] = {
    "start: 0 in": ([(0.16, 0.0), (0.64, 0.0), LEFT_BEHIND], (0.0, -0.6, 0.0)),
    "2 in, robot below them": ([(0.16, GOAL_Y), (0.64, GOAL_Y), LEFT_BEHIND], (0.4, 0.72, 0.0)),
    "2 in, robot in the goal zone": (
        [(0.6, GOAL_Y), (0.95, GOAL_Y), LEFT_BEHIND],
        (-0.35, GOAL_Y, 0.0),
    ),
    "2 in, robot fetching the 3rd": (
        [(0.16, GOAL_Y), (0.64, GOAL_Y), LEFT_BEHIND],
        (-0.8, -0.3, 0.0),
    ),
    "2 in, 3rd half way up": ([(0.16, GOAL_Y), (0.64, GOAL_Y), (-0.8, 0.45)], (-0.8, 0.2, 0.0)),
    "3 in, robot below the 2": (
        [(0.16, GOAL_Y), (0.64, GOAL_Y), (-0.8, GOAL_Y)],
        (0.4, 0.72, 0.0),
    ),
    "3 in, robot below the 3rd": (
        [(0.16, GOAL_Y), (0.64, GOAL_Y), (-0.8, GOAL_Y)],
        (-0.8, 0.72, 0.0),
    ),
}


def place_robot(robot, x: float, y: float, angle: float) -> None:
    """Move the robot's every body (the gripper's fingers too) rigidly to this pose."""
    base = robot.body
    turn = angle - base.angle
    cos, sin = np.cos(turn), np.sin(turn)
    x0, y0 = base.position
    for body in [base, *getattr(robot, "fingers", [])]:
        dx, dy = body.position.x - x0, body.position.y - y0
        body.position = (x + cos * dx - sin * dy, y + sin * dx + cos * dy)
        body.angle += turn


def render_scenes(embodiment: str, size: int) -> tuple[list[np.ndarray], list[float]]:
    """Every scene of SCENES with this embodiment: its render and the env's eval_score."""
    env = xmagical.make_env(embodiment)
    env.reset(seed=0)
    scene = env.unwrapped
    frames, scores = [], []
    for blocks, (x, y, angle) in SCENES.values():
        for debris, xy in zip(scene.debris, blocks, strict=True):
            debris.body.position = xy
            debris.body.angle = 0.0
        place_robot(scene.robot, x, y, angle)
        scene.space.step(1e-4)  # refreshes the shapes' boxes, which eval_score reads
        frames.append(scene.render_view("allo", size))
        scores.append(scene.eval_score())
    env.close()
    return frames, scores


def last_frame(path: str, size: int) -> np.ndarray:
    """The last frame of a video file, RGB, resized to ``size``."""
    capture = cv2.VideoCapture(path)
    last = None
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        last = frame
    capture.release()
    if last is None:
        raise SystemExit(f"error: no frame could be read from {path}")
    rgb = cv2.cvtColor(last, cv2.COLOR_BGR2RGB)
    return cv2.resize(rgb, (size, size), interpolation=cv2.INTER_AREA)


def scene_table(rewards: dict[str, list[float]], scores: dict[str, list[float]]) -> str:
    """Markdown: a row per scene, a column per embodiment, 'reward (blocks in)'."""
    bodies = list(rewards)
    lines = [
        "| scene | " + " | ".join(bodies) + " |",
        "|---|" + "---|" * len(bodies),
    ]
    for i, name in enumerate(SCENES):
        cells = [f"{rewards[b][i]:+.2f} ({round(3 * scores[b][i])}/3)" for b in bodies]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compare_table(body: str, columns: dict[str, list[float]], scores: list[float]) -> str:
    """Markdown: a row per scene of ``body`` with its blocks in, a column per run."""
    lines = [
        f"| {body}: scene (blocks in) | " + " | ".join(columns) + " |",
        "|---|" + "---|" * len(columns),
    ]
    for i, name in enumerate(SCENES):
        cells = [f"{values[i]:+.2f}" for values in columns.values()]
        lines.append(f"| {name} ({round(3 * scores[i])}/3) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def run_label(run: Path) -> str:
    """A run folder's name without a sweep's ``-{id8}`` suffix."""
    head, _, tail = run.name.rpartition("-")
    return (
        head if head and len(tail) == 8 and all(c in "0123456789abcdef" for c in tail) else run.name
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--run", type=Path, action="append", required=True,
        help="Run with an embedded goal (repeatable).",
    )  # fmt: skip
    parser.add_argument("-o", "--out", type=Path, required=True, help="Image of the scenes.")
    parser.add_argument("--videos", default=None, help="Glob of RL eval videos (.mp4).")
    parser.add_argument("--body", choices=EMBODIMENTS, help="With several runs: compare them here.")
    args = parser.parse_args()
    torch.set_num_threads(1)
    paths = sorted(glob.glob(args.videos)) if args.videos else []
    if args.videos and not paths:
        raise SystemExit(f"error: no video matches {args.videos}")
    compared: dict[str, list[float]] = {}
    rendered: dict[int, dict[str, tuple[list[np.ndarray], list[float]]]] = {}  # by size
    for k, run in enumerate(args.run):
        reward = load_reward(run)
        size = reward.render_size or 384
        size = size if isinstance(size, int) else size[0]
        if size not in rendered:  # runs of one resolution score the same renders
            rendered[size] = {body: render_scenes(body, size) for body in EMBODIMENTS}
        rewards, scores, rows = {}, {}, []
        for body in EMBODIMENTS:
            frames, scores[body] = rendered[size][body]
            rewards[body] = [float(v) for v in reward(np.stack(frames))]
            rows.append(np.concatenate(frames, axis=1))
        print(f"learned reward of {run} (0 = the goal embedding; blocks in the goal):\n")
        print(scene_table(rewards, scores) + "\n")
        if args.body:
            compared[run_label(run)] = rewards[args.body]
        if k == 0:  # the scenes look the same whoever scores them
            image = cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            if not cv2.imwrite(str(args.out), image):
                raise SystemExit(f"error: could not write {args.out}")
            print(f"scenes: {args.out} (rows {', '.join(EMBODIMENTS)}; columns as the table)\n")
        if paths:
            values = reward(np.stack([last_frame(p, size) for p in paths]))
            print(f"last frame of each video, by {run}:\n\n| video | reward |\n|---|---|")
            for path, value in zip(paths, values, strict=True):
                print(f"| {path} | {float(value):+.2f} |")
            print()
    if args.body:
        print(compare_table(args.body, compared, scores[args.body]))


if __name__ == "__main__":
    main()
