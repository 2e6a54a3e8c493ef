"""Progress on stderr: plain, complete, periodic lines where it is not a terminal (a
batch job's log), a bar where it is; the same helper for every command."""

from __future__ import annotations

import io

from rich.console import Console
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_cli.progress import RunProgress, clock_text


class Clock:
    """A clock the test moves by hand (no test waits for real time)."""

    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def plain(clock: Clock) -> tuple[RunProgress, io.StringIO]:
    out = io.StringIO()
    console = Console(file=out, force_terminal=False, width=80)
    return RunProgress(console, ("loss", "valid"), every_s=30.0, clock=clock), out


def test_a_log_gets_a_line_at_the_start_then_every_interval_and_at_the_end():
    clock = Clock()
    progress, out = plain(clock)
    progress.add("pretrain", 3000, unit="it")
    progress.update("pretrain", 100, loss="loss 0.5000")
    clock.now += 10
    progress.update("pretrain", 200, loss="loss 0.4000")  # too soon for a line
    clock.now += 20
    progress.update("pretrain", 1200, loss="loss 0.0085", valid="valid 0.0123 " + "x" * 60)
    clock.now += 60
    progress.update("pretrain", 3000, loss="loss 0.0010")  # the end: always a line
    progress.stop()
    lines = out.getvalue().splitlines()
    assert len(lines) == 3, lines
    assert lines[0] == "pretrain 100/3000 (3%)  loss 0.5000  elapsed 0:00:00"
    # 1100 iterations in 30 s since the last line: 36.7 it/s, 1800 left: 49 s
    assert lines[1] == (
        f"pretrain 1200/3000 (40%)  loss 0.0085  valid 0.0123 {'x' * 60}  36.7 it/s  "
        "elapsed 0:00:30  eta 0:00:49"
    )  # complete, though longer than the console's 80 columns
    assert lines[2] == "pretrain 3000/3000 (100%)  loss 0.0010  valid 0.0123 " + "x" * 60 + (
        "  30 it/s  elapsed 0:01:30"
    )


def test_an_interrupted_task_ends_its_log_with_its_last_state():
    clock = Clock()
    progress, out = plain(clock)
    progress.add("train-rl", 1000, unit="steps")
    progress.update("train-rl", 100)
    clock.now += 5
    progress.update("train-rl", 150)
    progress.stop()
    progress.stop()  # stopping twice prints nothing more
    lines = out.getvalue().splitlines()
    assert [line.split("  ")[0] for line in lines] == [
        "train-rl 100/1000 (10%)",
        "train-rl 150/1000 (15%)",
    ]
    assert "10 steps/s" in lines[1] and "eta 0:01:25" in lines[1]


def test_tasks_are_timed_apart_and_nothing_is_printed_before_the_first_update():
    clock = Clock()
    progress, out = plain(clock)
    for emb in ("gripper", "longstick"):
        progress.add(emb, 10, unit="demos")
    progress.print("a line of its own, never wrapped " + "y" * 80)
    progress.update("gripper", advance=1)
    clock.now += 31
    progress.update("longstick", advance=1)  # its first line, though 31 s passed
    progress.update("gripper", advance=1)
    lines = out.getvalue().splitlines()
    assert lines[0].endswith("y" * 80) and len(lines) == 4
    assert lines[1].startswith("gripper 1/10") and lines[2].startswith("longstick 1/10")
    assert lines[3].startswith("gripper 2/10") and "elapsed 0:00:31" in lines[3]
    idle, idle_out = plain(Clock())
    idle.add("never", 5)
    idle.stop()
    assert idle_out.getvalue() == ""  # a command refused up front prints only its error


def test_a_terminal_gets_the_bar_and_no_log_lines():
    out = io.StringIO()
    progress = RunProgress(Console(file=out, force_terminal=True, width=120), ("loss",))
    progress.add("pretrain", 10, unit="it")
    progress.update("pretrain", 5, loss="loss 0.5")
    progress.stop()
    text = out.getvalue()
    assert "━" in text and "5/10" in text and "elapsed" not in text


def test_clock_text_reads_as_hours_minutes_seconds():
    assert [clock_text(s) for s in (0, 59.6, 3661, 90000)] == [
        "0:00:00",
        "0:01:00",
        "1:01:01",
        "25:00:00",
    ]


def test_pretrain_logs_plain_lines_when_stderr_is_not_a_terminal(tiny_dataset, tmp_path):
    from conftest import tiny_pretrain_args

    args = ["--data", str(tiny_dataset), "--out", str(tmp_path / "run"), "--max-iters", "2"]
    result = CliRunner().invoke(app, ["pretrain", *args, *tiny_pretrain_args(16)])
    assert result.exit_code == 0, result.output
    lines = [line for line in result.stderr.splitlines() if line.startswith("pretrain ")]
    assert lines[0].startswith("pretrain 0/2 (0%)  valid ") and "elapsed" in lines[0]
    assert lines[-1].startswith("pretrain 2/2 (100%)  loss ") and "valid " in lines[-1]
    assert "…" not in result.stderr and "━" not in result.stderr
