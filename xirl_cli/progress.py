"""Progress of a long command on stderr, the same for every command: a rich bar where
stderr is a terminal, plain periodic lines where it is not.

A bar redraws itself in place, which a log file or a pipe cannot show: rich then prints
it once, at the end, cut at 80 columns. A batch job's log needs lines that stand alone
instead, each complete (no width limit) and greppable:

    pretrain 1200/3000 (40%)  loss 0.0085  valid 0.0123  2.31 it/s  elapsed 0:08:40  eta 0:13:00

one when a task starts, then at most one every ``PLAIN_EVERY_S`` seconds, and the last
state when it ends (finished or interrupted). The rate and ETA are those since the
previous line, so the ETA follows a run whose speed changes (random seed steps, then
updates). The display starts at the first update, so a command refused up front
prints only its error.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text

PLAIN_EVERY_S = 30.0  # a log line at most this often per task: readable, still alive


@dataclass
class _Task:
    """What a plain line needs of one task: its state and when it was last printed."""

    label: str
    total: int | None
    unit: str
    fields: dict[str, str]
    started: float
    completed: int = 0
    printed_at: float | None = None  # the clock at the last line printed
    printed_completed: int = 0
    speed: float | None = None  # units/s over the interval before the last line
    dirty: bool = False  # updated since the last line


class _CountColumn(MofNCompleteColumn):
    """``n/total``; nothing for a task that is not counted (rich would show ``0/?``)."""

    def render(self, task: Task) -> Text:
        return Text("") if task.total is None else super().render(task)


class _SpeedColumn(ProgressColumn):
    """The task's recent rate in its unit (rich's own speed column is for bytes)."""

    def render(self, task: Task) -> Text:
        speed = task.finished_speed or task.speed
        unit = task.fields.get("unit", "")
        return Text("" if speed is None or not unit else f"{rate_text(speed)} {unit}/s")


class RunProgress:
    """One or more counted tasks (iterations, env steps, demos) with text fields.

    ``fields`` are the names of the text fields every task shows after its count (the
    key metrics, each formatted by the command: "loss 0.0085"); ``clock`` is for tests.
    """

    def __init__(
        self,
        console: Console,
        fields: tuple[str, ...] = (),
        every_s: float = PLAIN_EVERY_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.console = console
        self.fields = fields
        self.every_s = every_s
        self.clock = clock
        self.plain = not console.is_terminal
        self.tasks: dict[str, _Task] = {}
        self.ids: dict[str, TaskID] = {}
        self.bar = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            _CountColumn(),
            *(TextColumn(f"{{task.fields[{name}]}}") for name in fields),
            _SpeedColumn(),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=console,
        )
        self.started = False

    def add(self, label: str, total: int | None, unit: str = "") -> str:
        """A task named ``label`` of ``total`` units (None: not counted); returns its key."""
        self.tasks[label] = _Task(label, total, unit, dict.fromkeys(self.fields, ""), 0.0)
        self.ids[label] = self.bar.add_task(
            label, total=total, unit=unit, **dict.fromkeys(self.fields, "")
        )
        return label

    def update(
        self, label: str, completed: int | None = None, advance: int = 0, **fields: str
    ) -> None:
        """Set (``completed``) or advance the count of task ``label``, and its fields."""
        now = self._start()
        task = self.tasks[label]
        if task.printed_at is None and not task.dirty:
            task.started = now
            task.printed_completed = task.completed if completed is None else completed
        task.completed = (task.completed if completed is None else completed) + advance
        task.fields.update(fields)
        task.dirty = True
        if not self.plain:
            self.bar.update(self.ids[label], completed=task.completed, **fields)
            return
        done = task.total is not None and task.completed >= task.total
        if task.printed_at is None or done or now - task.printed_at >= self.every_s:
            self._print_task(task, now)

    def print(self, text: str) -> None:
        """A line of its own (above the bar on a terminal), never wrapped."""
        self._start()  # the same console: rich prints it above a live bar
        self.console.print(text, markup=False, highlight=False, soft_wrap=True)

    def stop(self) -> None:
        """End the display; in a log, each task's last state is its last line."""
        if not self.started:
            return
        if self.plain:
            now = self.clock()
            for task in self.tasks.values():
                if task.dirty:
                    self._print_task(task, now)
        else:
            self.bar.stop()
        self.started = False

    # -- internals -----------------------------------------------------------------
    def _start(self) -> float:
        if not self.started:
            if not self.plain:
                self.bar.start()
            self.started = True
        return self.clock()

    def _print_task(self, task: _Task, now: float) -> None:
        if task.printed_at is not None and now > task.printed_at:
            task.speed = (task.completed - task.printed_completed) / (now - task.printed_at)
        self.console.print(plain_line(task, now), markup=False, highlight=False, soft_wrap=True)
        task.printed_at, task.printed_completed, task.dirty = now, task.completed, False


def plain_line(task: _Task, now: float) -> str:
    """``label n/total (p%)  fields...  rate unit/s  elapsed h:mm:ss  eta h:mm:ss``."""
    head = task.label
    if task.total is not None:
        share = f" ({task.completed / task.total:.0%})" if task.total else ""
        head += f" {task.completed}/{task.total}{share}"
    parts = [head, *(v for v in task.fields.values() if v)]
    if task.speed is not None and task.unit:
        parts.append(f"{rate_text(task.speed)} {task.unit}/s")
    parts.append(f"elapsed {clock_text(now - task.started)}")
    remaining = None if task.total is None else task.total - task.completed
    if remaining is not None and remaining > 0 and task.speed:
        parts.append(f"eta {clock_text(remaining / task.speed)}")
    return "  ".join(parts)


def rate_text(speed: float) -> str:
    """Three significant figures, no exponent: 0.0123, 2.31, 165."""
    return f"{speed:.3g}" if speed < 1000 else f"{speed:.0f}"


def clock_text(seconds: float) -> str:
    """``h:mm:ss``, as rich's elapsed and remaining columns show time."""
    whole = max(0, round(seconds))
    return f"{whole // 3600}:{whole // 60 % 60:02d}:{whole % 60:02d}"
