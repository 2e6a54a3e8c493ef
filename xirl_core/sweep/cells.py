"""What a cell of each stage does, and ``execute_cell``, the one function a backend runs.

A cell runs the library function of its stage (``collect_dataset``, ``pretrain``,
``embed_goal``, ``evaluate_encoder``, ``train_sac``) on its resolved settings, with
everything it prints (Python and native code alike) going to its own log file. Each of
those functions resumes from what its output folder holds, so a cell that was
interrupted continues where it stopped when it runs again. When the function
returns, the cell writes its done record (``cells/{id}.json``), which is what makes a
later sweep skip it; a cell that fails writes none, and its error's last line is
returned to the scheduler, the traceback left in the log.

``execute_cell`` takes and returns plain dicts, so a worker process or a Ray task
(``xirl_core.sweep.backends``) can run it anywhere the sweep folder is visible.
"""

from __future__ import annotations

import abc
import contextlib
import json
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable, Iterator
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, Any, ClassVar

from xirl_core.folder_lock import LOCK_NAME, wait_unlocked
from xirl_core.io import atomic_write_json
from xirl_core.registry import Registry
from xirl_core.run_folder import CHECKPOINT_DIR, CONFIG_FILE, METRICS_FILE, read_metrics

Say = Callable[[str], None]
RECORD_FORMAT = 1
# How long a stopped cell may take to save its checkpoint and return: a SAC step and a
# save take seconds. A stopped driver kills its workers after it, a worker whose driver
# died ends itself after it, and a cell whose folder is held waits a little longer.
STOP_GRACE_S = 120.0


class Stage(abc.ABC):
    """One stage of the pipeline: where its cells write, when a cell counts as done or
    started, and how one runs (``run``, in the worker)."""

    name: ClassVar[str]
    folder: ClassVar[str | None]  # sub-folder of the sweep holding its outputs

    def lock(self) -> tuple[str, str] | None:
        """(lock file, command) that the stage's library function takes in its folder."""
        return None

    def complete(self, path: Path) -> bool:
        """Whether ``path`` holds the output a done record vouches for."""
        return path.exists()

    def started(self, path: Path) -> bool:
        """Whether an unfinished cell left something to resume from in ``path``."""
        return False

    @abc.abstractmethod
    def run(self, task: dict[str, Any], say: Say) -> dict[str, Any]:
        """Run the cell of ``task``; returns a small JSON summary for its done record."""


class CollectStage(Stage):
    name = "collect"
    folder = "data"

    def lock(self) -> tuple[str, str]:
        from xirl_core.data.collect import LOCK_NAME as COLLECT_LOCK

        return COLLECT_LOCK, "collect"

    def complete(self, path: Path) -> bool:
        from xirl_core.data.manifest import manifest_path

        return manifest_path(path).is_file()

    def started(self, path: Path) -> bool:
        return path.is_dir() and any(path.iterdir())

    def run(self, task: dict[str, Any], say: Say) -> dict[str, Any]:
        from xirl_core.config.collect import CollectConfig
        from xirl_core.data import collect_dataset

        config = CollectConfig.model_validate(task["config"])

        def event(e: Any) -> None:
            say(f"demo {e.embodiment} {e.index} ({e.split}): {e.status}, {e.attempts} attempts")

        summary = collect_dataset(config, on_event=event)
        return {"generated": summary.generated, "resumed": summary.resumed}


class PretrainStage(Stage):
    name = "pretrain"
    folder = "pretrain"

    def lock(self) -> tuple[str, str]:
        return LOCK_NAME, "pretrain"

    def complete(self, path: Path) -> bool:
        return (path / CONFIG_FILE).is_file() and (path / CHECKPOINT_DIR).is_dir()

    def started(self, path: Path) -> bool:
        return (path / CONFIG_FILE).is_file()

    def run(self, task: dict[str, Any], say: Say) -> dict[str, Any]:
        from xirl_core.config.pretrain import PretrainConfig
        from xirl_core.pretrain import pretrain

        run = Path(task["path"])
        pretrain(
            PretrainConfig.model_validate(task["config"]), run, on_log=_say_json(say), on_note=say
        )
        evals = [r for r in read_metrics(run) if any(k.startswith("valid/") for k in r)]
        return evals[-1] if evals else {}


class EmbedGoalStage(Stage):
    name = "embed-goal"
    folder = None  # writes goal.npy and reward.json into its pretraining run

    def lock(self) -> tuple[str, str]:
        return LOCK_NAME, "pretrain"

    def complete(self, path: Path) -> bool:
        from xirl_core.reward.goal import REWARD_FILE

        return (path / REWARD_FILE).is_file()

    def run(self, task: dict[str, Any], say: Say) -> dict[str, Any]:
        from xirl_core.devices import resolve_device
        from xirl_core.reward import embed_goal
        from xirl_core.sweep.grid import EmbedGoalSettings

        settings = EmbedGoalSettings.model_validate(task["config"])
        info = embed_goal(
            Path(task["path"]), distance=settings.distance, device=resolve_device(settings.device)
        )
        say(json.dumps(info, sort_keys=True))
        wanted = ("kind", "distance", "distance_scale", "num_videos")
        return {k: info[k] for k in wanted if k in info}


class EvalAlignmentStage(Stage):
    name = "eval-alignment"
    folder = "alignment"

    def run(self, task: dict[str, Any], say: Say) -> dict[str, Any]:
        from xirl_core.devices import resolve_device
        from xirl_core.evaluation.encoder_report import evaluate_encoder, write_report
        from xirl_core.sweep.grid import AlignmentSettings

        settings = AlignmentSettings.model_validate(task["config"])
        report = evaluate_encoder(
            Path(task["input"]),
            split=settings.split,
            max_videos=settings.max_videos,
            rollouts=settings.rollouts,
            device=resolve_device(settings.device),
            on_progress=say,
            scenes=settings.scenes,
        )
        out = Path(task["path"])
        out.parent.mkdir(parents=True, exist_ok=True)
        write_report(report, out)
        return {
            emb: (entry["cross"] or {}).get("kendall_tau")
            for emb, entry in report["embodiments"].items()
        }


class TrainRLStage(Stage):
    name = "train-rl"
    folder = "rl"

    def lock(self) -> tuple[str, str]:
        return LOCK_NAME, "train-rl"

    def complete(self, path: Path) -> bool:
        return (path / CONFIG_FILE).is_file() and (path / METRICS_FILE).is_file()

    def started(self, path: Path) -> bool:
        return (path / CONFIG_FILE).is_file()

    def run(self, task: dict[str, Any], say: Say) -> dict[str, Any]:
        from xirl_core.config.rl import RLConfig
        from xirl_core.rl import train_sac

        run = Path(task["path"])
        train_sac(RLConfig.model_validate(task["config"]), run, on_log=_say_json(say))
        evals = [r for r in read_metrics(run) if "eval/success" in r]
        return {k: v for k, v in evals[-1].items() if k != "wall_time"} if evals else {}


STAGES: Registry[Stage] = Registry(
    "stage",
    {
        stage.name: stage
        for stage in (
            CollectStage(),
            PretrainStage(),
            EmbedGoalStage(),
            EvalAlignmentStage(),
            TrainRLStage(),
        )
    },
)


def read_record(path: Path) -> dict[str, Any] | None:
    """A cell's done record, or None when there is none (or it is unreadable)."""
    try:
        record = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return record if isinstance(record, dict) else None


def execute_cell(task: dict[str, Any]) -> dict[str, Any]:
    """Run one cell (a task of ``Plan.task``): ``{"id", "status": "done" | "failed",
    "seconds", "error" (failed), "summary" (done)}``. Never raises for a failing cell."""
    start = time.perf_counter()
    log = Path(task["log"])
    stage = STAGES[task["stage"]]
    with _output_to(log) as stream:

        def say(text: str) -> None:
            stream.write(text.rstrip("\n") + "\n")

        say(f"=== {task['stage']} {task['name']} {task['id']} on {platform.node()} at {_now()}")
        try:
            lock = stage.lock()
            if lock is not None:
                name, what = lock
                wait_unlocked(Path(task["path"]), what, STOP_GRACE_S + 10, name, say)
            summary = stage.run(task, say)
        except KeyboardInterrupt as exc:  # a stop signal; a training loop saved first
            seconds = time.perf_counter() - start
            say(f"=== interrupted after {seconds:.1f} s ({exc or 'a stop signal'})")
            raise
        except Exception as exc:  # noqa: BLE001 (a failed cell must not stop the sweep)
            traceback.print_exc(file=stream)
            seconds = time.perf_counter() - start
            say(f"=== failed after {seconds:.1f} s")
            return {
                "id": task["id"],
                "status": "failed",
                "seconds": seconds,
                "error": _one_line(exc),
            }
        seconds = time.perf_counter() - start
        say(f"=== done in {seconds:.1f} s")
    record = {
        "format": RECORD_FORMAT,
        "id": task["id"],
        "stage": task["stage"],
        "name": task["name"],
        "status": "done",
        "seconds": round(seconds, 3),
        "finished_at": _now(),
        "host": platform.node(),
        "summary": _jsonable(summary),
    }
    Path(task["record"]).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(Path(task["record"]), record)
    return {"id": task["id"], "status": "done", "seconds": seconds, "summary": record["summary"]}


@contextlib.contextmanager
def _output_to(log: Path) -> Iterator[IO[str]]:
    """Everything written to stdout and stderr (file descriptors 1 and 2, so native
    code's output too) goes to ``log`` (appended) until the block ends."""
    log.parent.mkdir(parents=True, exist_ok=True)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    with open(log, "a", encoding="utf-8", buffering=1) as stream:
        os.dup2(stream.fileno(), 1)
        os.dup2(stream.fileno(), 2)
        try:
            yield stream
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


def _say_json(say: Say) -> Callable[[dict[str, Any]], None]:
    return lambda record: say(json.dumps(_jsonable(record), sort_keys=True))


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _jsonable(value: Any) -> Any:
    """Plain JSON values (numpy scalars and the like become numbers or text)."""
    return json.loads(
        json.dumps(value, default=lambda v: v.item() if hasattr(v, "item") else str(v))
    )


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")
