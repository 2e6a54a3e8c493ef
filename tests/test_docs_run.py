"""Every shell block of README.md and docs/guide/*.md runs as written.

The pages are read in a fixed order (a page uses the folders the ones before it made:
collect.md's checkpoint policy is the run train-rl.md trains), each ```bash block is
run whole with bash, each ```console command (a line starting with ``$ ``) alone, and
each ```python block with the venv's python. A console command shown with an
``error:`` line must fail with one; every other command must succeed.
``XIRL_DOCS_SMOKE=1`` caps the sizes (xirl_core.config.smoke) so that the README's
full-size commands finish in seconds; the commands themselves are not changed.

The guide writes to the absolute ``/tmp/g`` it tells a reader to use: it is made
afresh (a lock keeps two runs of this test apart), and each page runs in a scratch
folder of its own that has the repository's ``.venv``, ``scripts``, ``experiments``
and ``benchmarks`` linked in, as a checkout's root would.
"""

from __future__ import annotations

import fcntl
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from xirl_core.config.collect import CollectConfig
from xirl_core.config.layers import resolve_layers
from xirl_core.config.pretrain import (
    PretrainConfig,
    PretrainDataConfig,
    TrainConfig,
    pretrain_preset,
)
from xirl_core.config.rl import RLConfig
from xirl_core.config.smoke import SMOKE_VARIABLE, capped

ROOT = Path(__file__).resolve().parents[1]
GUIDE = ROOT / "docs" / "guide"
SCRATCH = Path("/tmp/g")
LINKED = (".venv", "scripts", "experiments", "benchmarks")

# The order a reader runs the pages in; index.md's pipeline makes the same folders as
# the command pages, so /tmp/g is emptied after it.
PAGES = (
    "docs/guide/index.md",
    "docs/guide/collect.md",
    "docs/guide/pretrain.md",
    "docs/guide/embed-goal.md",
    "docs/guide/eval-alignment.md",
    "docs/guide/train-rl.md",
    "docs/guide/visualize.md",
    "docs/guide/sweep.md",
    "docs/guide/own-videos.md",
    "docs/guide/architecture.md",
    "docs/guide/reproduce-paper.md",
    "README.md",
)
FRESH_AFTER = {"docs/guide/index.md"}
# Blocks that need a later page's folders wait for it: (page, text in the block) -> page.
DEFERRED = {("docs/guide/collect.md", "checkpoint:/tmp/g/rl-env-s0"): "docs/guide/train-rl.md"}
# Blocks that cannot run small, (page, text in the block) -> why.
SKIPPED = {
    ("README.md", "bash scripts/quickstart.sh"): "quickstart.sh and test.sh set up .venv and "
    "run the whole test suite (this test included) or a 10-minute pipeline",
    ("README.md", '-m "not slow"'): "the quick test loop runs the test suite (this test "
    "is left out of it, the rest is run by this suite already)",
    ("README.md", "benchmarks/env_throughput.py"): "the benchmarks time minutes of work; "
    "they have no size to shrink",
    ("docs/guide/reproduce-paper.md", "for emb in"): "the paper's experiments: four bodies x "
    "ten SAC runs of the paper preset each, hours even at smoke sizes",
    ("docs/guide/reproduce-paper.md", "paper-cross.yaml             # run it"): "the paper's "
    "161-cell sweep (its --dry-run plan runs)",
}
TIMEOUT_S = 600


@dataclass(frozen=True)
class Command:
    """One thing to run: a console command, or a whole bash or python block."""

    page: str
    kind: str  # bash, console or python
    text: str
    error: str | None  # the error line a console command is shown with


def blocks(page: str) -> list[tuple[str, str]]:
    """The (kind, text) of the page's bash, console and python blocks, in order."""
    text = (ROOT / page).read_text(encoding="utf-8")
    return re.findall(r"^```(bash|console|python)\n(.*?)^```", text, re.S | re.M)


def console_commands(page: str, text: str) -> list[Command]:
    """The ``$ `` commands of a console block, continuation lines joined to theirs."""
    found: list[Command] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if not lines[i].startswith("$ "):
            i += 1
            continue
        command = [lines[i][2:]]
        while command[-1].endswith("\\") and i + 1 < len(lines):
            i += 1
            command.append(lines[i])
        i += 1
        output = []
        while i < len(lines) and not lines[i].startswith("$ "):
            output.append(lines[i])
            i += 1
        error = next((line for line in output if line.startswith("error:")), None)
        found.append(Command(page, "console", "\n".join(command), error))
    return found


def page_commands(page: str) -> Iterator[tuple[str, list[Command]]]:
    """The block text and commands of each block of the page."""
    for kind, text in blocks(page):
        if kind == "console":
            yield text, console_commands(page, text)
        else:
            yield text, [Command(page, kind, text, None)]


def entry(table: dict[tuple[str, str], str], page: str, text: str) -> str | None:
    """The value of the page's first entry of ``table`` whose text is in ``text``."""
    return next((value for (p, part), value in table.items() if p == page and part in text), None)


def run_order() -> list[Command | str]:
    """Every command to run, in order, with the page name where /tmp/g is emptied."""
    order: list[Command | str] = []
    waiting: dict[str, list[Command]] = {}
    for page in PAGES:
        for text, commands in page_commands(page):
            if entry(SKIPPED, page, text) is not None:
                continue
            after = entry(DEFERRED, page, text)
            if after is not None:
                waiting.setdefault(after, []).extend(commands)
            else:
                order.extend(commands)
        order.extend(waiting.pop(page, []))
        if page in FRESH_AFTER:
            order.append(page)
    return order


def scratch_folder(base: Path, page: str) -> Path:
    """A folder like the repository root, for the commands that name ``.venv`` etc."""
    folder = base / Path(page).stem
    if not folder.is_dir():
        folder.mkdir(parents=True)
        for name in LINKED:
            (folder / name).symlink_to(ROOT / name)
    return folder


def fresh_scratch() -> None:
    shutil.rmtree(SCRATCH, ignore_errors=True)
    SCRATCH.mkdir(parents=True)


def run(command: Command, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    if command.kind == "python":
        argv = [str(ROOT / ".venv" / "bin" / "python"), "-c", command.text]
    else:
        argv = ["bash", "-e", "-o", "pipefail", "-c", command.text]
    return subprocess.run(
        argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=TIMEOUT_S, check=False
    )


def verdict(command: Command, done: subprocess.CompletedProcess) -> str | None:
    """What is wrong with how the command ended, or None."""
    if command.error is None:
        if done.returncode != 0:
            return f"failed with exit status {done.returncode}"
        return None
    if done.returncode == 0:
        return f"succeeded, but the page shows {command.error!r}"
    errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    if len(errors) != 1:
        return f"exit status {done.returncode} without one error line"
    return None


def test_smoke_sizes_change_nothing_unless_asked(monkeypatch):
    monkeypatch.delenv(SMOKE_VARIABLE, raising=False)
    assert CollectConfig().num_demos == 1000
    assert TrainConfig().max_iters == 3000
    assert capped("rollouts", 20) == 20
    monkeypatch.setenv(SMOKE_VARIABLE, "0")
    assert CollectConfig(num_demos=500).num_demos == 500
    monkeypatch.setenv(SMOKE_VARIABLE, "1")
    assert CollectConfig().num_demos == 10
    assert CollectConfig(num_demos=3).num_demos == 3
    assert TrainConfig().max_iters == 80
    # nested settings too, defaults and given ones: the cpu preset's 32 frames a video
    data = resolve_layers(PretrainConfig, pretrain_preset("cpu")).data
    assert (
        data.frames_per_video == 16 and PretrainDataConfig(frames_per_video=8).frames_per_video == 8
    )
    config = RLConfig(embodiment="gripper", steps=100_000, seed_steps=5000, eval_episodes=50)
    assert (config.steps, config.seed_steps, config.eval_episodes) == (1200, 200, 2)
    assert capped("rollouts", 20) == 4


def test_every_skipped_or_deferred_block_exists():
    for page, part in [*SKIPPED, *DEFERRED]:
        assert any(part in text for _, text in blocks(page)), (page, part)


@pytest.mark.slow
def test_every_shell_block_of_the_docs_runs(tmp_path):
    env = {
        **os.environ,
        SMOKE_VARIABLE: "1",
        "HOME": str(tmp_path / "home"),
        "PATH": f"{ROOT / '.venv' / 'bin'}{os.pathsep}{os.environ['PATH']}",
        "PYTHONPATH": str(ROOT),
    }
    (tmp_path / "home").mkdir()
    problems = []
    with open(Path("/tmp") / "xirl-docs-g.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        fresh_scratch()
        page, cwd = None, tmp_path
        for item in run_order():
            if isinstance(item, str):
                fresh_scratch()
                continue
            if item.page != page:
                page, cwd = item.page, scratch_folder(tmp_path, item.page)
            start = time.monotonic()
            done = run(item, cwd, env)
            wrong = verdict(item, done)
            if wrong is not None:
                tail = "\n".join((done.stdout + done.stderr).splitlines()[-6:])
                problems.append(f"{item.page}: {item.text}\n  {wrong}\n{tail}")
            elif item.kind == "console" and (step := re.fullmatch(r"cd (\S+)", item.text)):
                cwd = cwd / step.group(1)
            took = time.monotonic() - start
            shown = item.text.splitlines()[0][:70]
            print(f"{took:5.1f}s {item.page}: {shown} {wrong or ''}", file=sys.stderr)
    assert not problems, "\n\n".join(problems)
