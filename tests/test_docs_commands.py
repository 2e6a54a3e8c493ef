"""The README's commands name what its own collect command makes: the demo the reward
is plotted for is a valid one of that dataset."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

from xirl_core.data.seeding import split_of

README = Path(__file__).resolve().parent.parent / "README.md"


def commands(text: str) -> list[list[str]]:
    """The ``xirl`` commands of the bash blocks, continuation lines joined, comments cut."""
    found = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words[:1] == ["xirl"]:
                found.append(words[1:])
    return found


def option(words: list[str], name: str) -> str:
    return words[words.index(name) + 1]


def test_the_readme_plots_the_reward_of_a_valid_demo_of_its_dataset():
    found = commands(README.read_text(encoding="utf-8"))
    collect = next(c for c in found if c[0] == "collect")
    seed, fraction = int(option(collect, "--seed")), float(option(collect, "--valid-fraction"))
    out, demos = option(collect, "--out"), int(option(collect, "--num-demos"))
    plot = next(c for c in found if c[:2] == ["visualize", "reward"])
    root, split, embodiment, demo = plot[2].rsplit("/", 3)
    assert root == out and split == "valid" and embodiment in option(collect, "--embodiments")
    assert int(demo) < demos and split_of(seed, int(demo), fraction) == "valid"
