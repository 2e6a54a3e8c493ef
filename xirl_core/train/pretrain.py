"""``pretrain``: train an encoder with a representation algorithm, resumably.

One shared loop for every algorithm (``xirl_core.algos``): draw a batch (videos mixed
across the training embodiments, the algorithm's frame sampler, per-video
augmentation), ``algorithm.compute_loss`` with the encoder in training mode, an Adam
step on the encoder and the algorithm's own modules. The run folder
(``xirl_core.train.run_folder``) gets the resolved config, the metadata, a metrics
record every ``log_every`` iterations (``train/loss``, the mean since the last record)
and every ``eval_every`` (``valid/loss`` on fixed un-augmented valid batches, encoder
in eval mode), and a checkpoint every ``checkpoint_every`` and at the end.

Early stopping (``train.early_stopping_patience``): after each evaluation, a new lowest
``valid/loss`` is written to ``checkpoints/best.pt`` (the run's model from then on);
``patience`` evaluations in a row without one end the training there. The count is in
the checkpoint, so a resumed run stops where an uninterrupted one does. An evaluation
that says the encoder is not learning (``xirl_core.train.learning_check``) is never a
best; from ``train.learning_check_after`` on, it also gets one warning line (when the
run turns so), and the verdict goes into metadata.json (``learning_check``).

An algorithm that does not train (``Algorithm.trains`` False: ImageNet features) gets
a run of zero iterations whose one checkpoint holds its initial weights; ImageNet
weights that are not there stop it before anything is written.

Calling ``pretrain`` again on the same folder resumes from its checkpoint, with the
model, the optimiser and every random generator restored, so the result is the one an
uninterrupted run gives; metrics logged after that checkpoint are dropped and redone.
A SIGINT or SIGTERM stops the loop after the iteration it came in, with a checkpoint
there (``xirl_core.stop_requests``), so an interrupted run loses no iteration; such a
checkpoint, between two records, also keeps the iterations since the last one, so the
next record is the uninterrupted run's too (timings aside).
A folder holding a run with other settings is refused (``max_iters``, the device and
the logging cadence may change; ``RESUMABLE_FIELDS``).

Nothing is written before every input has been read: the cheap checks
(``_preflight``), then the checkpoint or initial weights and the frames
(``_Trainer.prepare``, decoding once), and only then the folder. A bad input of any
kind, a corrupt frame included, leaves a new run's folder unmade and a resumed run's
files as they were, so the corrected command runs in the same folder.

One process at a time trains in a folder: it is claimed under its lock
(``xirl_core.folder_lock``), held to the end of training. A folder another process
holds is refused among the cheap checks already (no decoding first), and again, with
the folder checked anew, when it is claimed.
"""

from __future__ import annotations

import contextlib
import math
import os
import platform
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import torch

from xirl_core import __version__
from xirl_core.algos import ALGORITHMS
from xirl_core.algos.base import Algorithm
from xirl_core.config.base import absolute_paths, settings_diff
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.data.dataset import list_embodiments, list_splits, list_videos
from xirl_core.data.frame_cache import FrameCache
from xirl_core.data.manifest import manifest_path, read_manifest
from xirl_core.data.samplers import make_frame_sampler
from xirl_core.devices import resolve_device
from xirl_core.errors import DatasetError, RunError
from xirl_core.folder_lock import check_unlocked, folder_lock, has_entries
from xirl_core.io import file_sha256
from xirl_core.models.precision import FastEncoder, resolve_precision
from xirl_core.models.resnet import find_imagenet_checkpoint
from xirl_core.stop_requests import StopRequest, stop_requests
from xirl_core.train import run_folder as rf
from xirl_core.train.batches import BatchSource
from xirl_core.train.factory import (
    build_algorithm,
    build_augment,
    build_encoder,
    build_optimizer,
    init_weights_note,
    initialise_encoder,
    missing_imagenet_checkpoint,
)
from xirl_core.train.learning_check import LearningCheck, not_learning
from xirl_core.train.validation import Validator
from xirl_core.versioning import code_version

LogCallback = Callable[[dict[str, Any]], None]
NoteCallback = Callable[[str], None]


def pretrain(
    config: PretrainConfig,
    out_dir: Path,
    on_log: LogCallback | None = None,
    on_note: NoteCallback | None = None,
    on_start: Callable[[], None] | None = None,
) -> Path:
    """Train (or resume) the run in ``out_dir``; returns ``out_dir``.

    ``on_log`` receives every metrics record as it is written; ``on_note`` one-line
    facts worth telling the user (the weights it started from, a resume); ``on_start``
    is called once the inputs passed every cheap check (so a caller announces a run
    only when it is going to start), before the frames are decoded (which takes a
    while on a large dataset: the announcement says what is under way) and before
    the folder is written. A frame that does not decode raises ``DatasetError``
    after ``on_start`` and still leaves the folder as it was.
    """
    run = Path(out_dir)
    config = absolute_paths(config)  # the stored config reads the same from anywhere
    _preflight(config, run)
    if on_start is not None:
        on_start()
    threads = config.train.num_threads or len(os.sched_getaffinity(0))
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        trainer = _Trainer(config, run, on_log, on_note)
        trainer.prepare()
        with _claimed_folder(run, config, trainer.checkpoint, trainer.corrupt):
            trainer.run()
    finally:
        torch.set_num_threads(previous_threads)
    return run


def write_untrained_run(config: PretrainConfig, out_dir: Path) -> Path:
    """A run folder of the same encoder, initialised with the same seed, never trained
    (``max_iters`` 0): the control that shows what training adds."""
    untrained = config.model_copy(
        update={"train": config.train.model_copy(update={"max_iters": 0})}
    )
    return pretrain(PretrainConfig.model_validate(untrained.to_dict()), out_dir)


def training_embodiments(config: PretrainConfig) -> list[str]:
    """``data.embodiments``, or every embodiment of the train split but the holdout."""
    data = config.data
    if data.embodiments:
        return list(data.embodiments)
    present = list_embodiments(data.root, "train")
    chosen = [e for e in present if e != data.holdout]
    if not chosen:
        raise DatasetError(
            f"no embodiment to train on in {data.root / 'train'} "
            f"(has: {', '.join(present) or 'none'}; holdout: {data.holdout})"
        )
    return chosen


# -- internals -------------------------------------------------------------------------
def _preflight(config: PretrainConfig, run: Path) -> None:
    """The checks a bad input fails, before anything is written to the run folder: an
    input error leaves no folder behind (nor a changed config.yaml in a resumed one),
    so the corrected command can use the same folder. Only decoding the frames, too
    slow to do twice, comes after (``_Trainer.prepare``, still before the folder is
    written)."""
    resolve_device(config.train.device)
    _check_holdout(config)
    embodiments = training_embodiments(config)
    root = config.data.root
    videos = list_videos(root, "train", embodiments)
    if not videos:
        raise DatasetError(f"no training videos of {embodiments} in {root}")
    batch = config.data.videos_per_batch
    if config.train.max_iters > 0 and len(videos) < batch:
        raise DatasetError(
            f"a batch holds data.videos_per_batch={batch} distinct videos, but "
            f"{root / 'train'} has {len(videos)} of {embodiments}; lower "
            f"data.videos_per_batch (at least 2) or train on more videos"
        )
    read_manifest(root)  # a broken dataset.json would fail at the metadata, later
    imagenet = (
        find_imagenet_checkpoint(config.model.weights) if config.model.init == "imagenet" else None
    )
    if imagenet is not None and rf.latest_checkpoint(run) is None:
        # Reads (and checks) the file the trainer will load (a resume loads none), so a bad
        # one fails here; under its own RNG state, so the caller's is untouched.
        with torch.random.fork_rng(devices=[]):
            initialise_encoder(build_encoder(config.model), config.model)
    algorithm = ALGORITHMS[config.algo]
    if not algorithm.trains and config.model.init == "imagenet" and imagenet is None:
        raise RunError(
            f"algorithm {config.algo} uses ImageNet weights as they are: "
            f"{missing_imagenet_checkpoint()} (nothing is downloaded)"
        )
    if config.train.early_stopping_patience is not None and config.train.max_iters > 0:
        valid = list_videos(root, "valid", embodiments) if "valid" in list_splits(root) else []
        if len(valid) < 2:
            raise DatasetError(
                f"early stopping needs valid/loss: at least 2 valid videos of {embodiments} "
                f"in {root / 'valid'} (found {len(valid)}); or set "
                "train.early_stopping_patience: null"
            )
    check_unlocked(run, "pretrain")
    _check_folder(run, config)


def _check_holdout(config: PretrainConfig) -> None:
    """A holdout the dataset does not have would silently train on every body. One with
    valid videos only is fine: a body with no training demos is the point of holding
    it out."""
    data = config.data
    if data.holdout is None:
        return
    root = Path(data.root)
    present = sorted({e for s in list_splits(root) for e in list_embodiments(root, s)})
    if data.holdout not in present:
        raise DatasetError(
            f"holdout {data.holdout!r} is in neither {root / 'train'} nor {root / 'valid'} "
            f"(the dataset has: {', '.join(present) or 'no embodiment'}); hold out one of those"
        )


def _check_folder(run: Path, config: PretrainConfig) -> None:
    """Refuse a folder holding another run, or a run already past ``max_iters``."""
    path = run / rf.CONFIG_FILE
    if path.is_file():
        old = rf.load_config(run)  # which refuses an RL run's folder by name
        diff = settings_diff(absolute_paths(old).fingerprint(), config.fingerprint())
        if diff:
            raise RunError(
                f"{run} holds a run with other settings ({'; '.join(diff)}); "
                "use another folder, or the same settings to resume it"
            )
        latest = rf.latest_checkpoint(run)
        match = rf.CHECKPOINT_PATTERN.fullmatch(latest.name) if latest else None
        done = int(match.group(1)) if match else 0  # the name is the checkpoint's iteration
        if done > config.train.max_iters:
            raise RunError(
                f"{run} is at iteration {done}, past max_iters "
                f"{config.train.max_iters}; raise max_iters or use another folder"
            )
    elif has_entries(run):
        raise RunError(f"{run} is not empty and holds no {rf.CONFIG_FILE}; use another folder")


@contextlib.contextmanager
def _claimed_folder(
    run: Path, config: PretrainConfig, read: Path | None, corrupt: list[tuple[Path, str]]
) -> Iterator[None]:
    """Lock the folder (making it), write (or update) config.yaml, drop the ``corrupt``
    checkpoints the resume fell back past (else the newest name would still be a file
    that does not load), and hold the lock for the block. ``_check_folder`` ran before
    the inputs were read, the newest checkpoint ``read`` among them; another process
    may have trained in the folder since, so both are checked again under the lock,
    before anything is written."""
    with folder_lock(run, "pretrain"):
        _check_folder(run, config)
        if rf.latest_checkpoint(run) != read:
            raise RunError(
                f"another process trained in {run} while this one read its inputs; "
                "run the command again to resume from its new checkpoint"
            )
        config.save_yaml(run / rf.CONFIG_FILE)
        for path, _reason in corrupt:
            path.unlink(missing_ok=True)
        yield


class _Trainer:
    """One run: ``prepare`` reads every input and writes nothing, ``run`` writes the
    folder (claimed in between) and trains."""

    def __init__(
        self,
        config: PretrainConfig,
        run: Path,
        on_log: LogCallback | None,
        on_note: NoteCallback | None,
    ) -> None:
        self.config = config
        self.run_dir = run
        self.on_log = on_log
        self.on_note = on_note or (lambda _text: None)
        self.device = resolve_device(config.train.device)
        self.precision = resolve_precision(config.train.precision, self.device)
        self.embodiments = training_embodiments(config)
        # The loss's own draws (stochastic matching), apart from the batches' generators.
        loss_seed = np.random.SeedSequence([config.train.seed, 2]).generate_state(1)[0]
        self.loss_gen = torch.Generator().manual_seed(int(loss_seed))
        self.algo: Algorithm = build_algorithm(config, generator=self.loss_gen)
        self.sampler = make_frame_sampler(self.algo.frame_sampler, config.data.short_videos)
        with torch.random.fork_rng(devices=[]):  # the caller's global RNG stays untouched
            torch.manual_seed(config.train.seed)
            self.encoder = build_encoder(config.model)
            self.algo.setup(self.encoder)  # after the encoder: its init unchanged
        self.encoder.to(self.device)
        self.algo.modules.to(self.device)
        self.forward = FastEncoder(self.encoder, self.precision, config.train.channels_last)
        params = [*self.encoder.parameters(), *self.algo.modules.parameters()]
        self.optimizer = build_optimizer(params, config.optim)
        self.stopping = _EarlyStopping(config.train.early_stopping_patience)
        self.learning = LearningCheck(config.train.learning_check_after)
        self.source: BatchSource | None = None
        self.validator: Validator | None = None
        self.iteration = 0
        self.start = 0  # the iteration this call starts from (a resume's checkpoint)
        self.resumed = False
        self.elapsed = 0.0
        self.window = _LogWindow()
        self.init_weights = "random"
        self.checkpoint: Path | None = None  # the newest file when ``prepare`` looked
        self.resumed_from: Path | None = None  # the newest that loads, resumed from
        self.corrupt: list[tuple[Path, str]] = []  # newer ones that do not, with why
        self.board: Any = None  # made by ``run``: its folder is part of the run folder
        try:  # a resumed run keeps the time it was first started and its initial weights
            previous = rf.load_metadata(run)
            self.started_at = previous["started_at"]
            self.init_weights = previous.get("init_weights", self.init_weights)
        except (RunError, KeyError):
            self.started_at = _now()

    def prepare(self) -> None:
        """Read the checkpoint (or the initial weights) and decode the frames, train
        and valid, writing nothing: a corrupt frame fails here, before the folder is
        claimed. Decoding is the slow part, done once, for ``run`` to train on."""
        cfg = self.config
        self.checkpoint = rf.latest_checkpoint(self.run_dir)
        found = rf.newest_readable_checkpoint(self.run_dir, self.device)
        state = None
        if found is not None:
            self.resumed_from, state, self.corrupt = found
            self._restore(state)
            self.resumed = True
        else:
            self.init_weights = initialise_encoder(self.encoder, cfg.model)
        self.start = self.iteration
        data = cfg.data
        if self.start < cfg.train.max_iters:
            train = FrameCache.load(
                data.root,
                "train",
                self.embodiments,
                data.image_size,
                data.frame_cache_dir,
                workers=data.load_workers,
            )
            self.source = BatchSource(
                train,
                self.sampler,
                data.videos_per_batch,
                data.frames_per_video,
                build_augment(cfg.augment),
                cfg.train.seed,
                second_view=self.algo.second_view,
                augment_per_frame=self.algo.augment_per_frame,
            )
            if state is not None and "batches" in state["rng"]:
                self.source.load_state_dict(state["rng"]["batches"])
        self.validator = Validator(
            cfg, self.embodiments, self.sampler, self.device, self.algo.second_view
        )

    def run(self) -> None:
        """Train from where ``prepare`` left off, in the claimed folder."""
        assert self.validator is not None, "prepare() comes first"
        cfg = self.config
        for path, reason in self.corrupt:
            self.on_note(
                f"warning: {reason}; resuming from {self.resumed_from} instead, and {path.name} "
                "is dropped"
            )
        if self.resumed:
            self.on_note(f"resuming {self.run_dir} at iteration {self.iteration}")
        else:
            self.on_note(init_weights_note(cfg.model.encoder, self.init_weights))
        if cfg.train.tensorboard:
            self.board = _board(self.run_dir / rf.TENSORBOARD_DIR)
        rf.truncate_metrics(self.run_dir, self.iteration)
        self._write_metadata("running")
        if self.iteration == 0 and self.validator.active:
            self._log_evaluation()
        if self.source is not None and not self.stopping.stopped:
            with stop_requests() as stop:
                self._loop(self.source, stop)
        if self.iteration > self.start or not self.resumed:  # else its bytes stay as they are
            self._save()
        if self.stopping.stopped:
            self.on_note(
                f"stopped early at iteration {self.iteration}: no lower valid/loss in "
                f"{self.stopping.patience} evaluations; the run's model is "
                f"{rf.CHECKPOINT_DIR}/{rf.BEST_CHECKPOINT} (iteration {self.stopping.best_iter}, "
                f"valid/loss {self.stopping.best_loss:.4g})"
            )
        self._write_metadata("finished")
        if self.board is not None:
            self.board.close()

    def _loop(self, source: BatchSource, stop: StopRequest) -> None:
        train = self.config.train
        window = self.window
        tick = time.perf_counter()
        self._train_mode()
        while self.iteration < train.max_iters and not self.stopping.stopped:
            batch = source.next(self.device)
            fetched = time.perf_counter()
            window.data_s += fetched - tick
            loss = self.algo.compute_loss(self.forward, batch)["loss"]
            if not math.isfinite(loss.item()):
                raise RunError(
                    f"loss became {loss.item()} at iteration {self.iteration + 1} of "
                    f"{self.run_dir}; lower optim.lr (the last checkpoint is kept)"
                )
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
            self.iteration += 1
            window.losses.append(loss.item())
            window.frames.append(batch.frame_idxs.shape[1])
            now = time.perf_counter()
            self.elapsed += now - tick
            window.seconds += now - tick
            tick = now
            last = self.iteration == train.max_iters
            if self.iteration % train.log_every == 0 or last:
                time_s = round(self.elapsed, 3)
                self._log({"iter": self.iteration, **window.record(), "time_s": time_s})
                self.window = window = _LogWindow()
            if self.validator.active and (self.iteration % train.eval_every == 0 or last):
                self._log_evaluation()
                self._train_mode()
            ends = last or self.stopping.stopped  # then ``run`` saves, after the loop
            if not ends and (self.iteration % train.checkpoint_every == 0 or stop.requested):
                self._save()
            if not ends and stop.requested:
                stop.stop()
            tick = time.perf_counter()  # logging, evaluation and saving are not timed

    def _train_mode(self) -> None:
        self.encoder.train()
        self.algo.modules.train()

    def _evaluate(self) -> dict[str, float]:
        """Validation figures; seeded on their own, so they draw nothing from training's
        generators (an evaluation never changes what training does next)."""
        assert self.validator is not None
        eval_algo = build_algorithm(self.config)
        eval_algo.modules = self.algo.modules  # the same trained modules, its own draws
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.config.train.seed)
            return self.validator.evaluate(eval_algo, self.forward)

    def _log_evaluation(self) -> None:
        """Evaluate, log, and let early stopping see the valid/loss (a new best is saved)."""
        figures = self._evaluate()
        self._log({"iter": self.iteration, **figures})
        reason = not_learning(figures)
        warning = self.learning.update(reason, self.iteration)
        if warning is not None:
            self.on_note(warning)
        if (
            self.stopping.enabled
            and reason is None
            and self.stopping.update(figures.get("valid/loss"), self.iteration)
        ):
            rf.save_best(
                self.run_dir,
                {
                    "model": self.encoder.state_dict(),
                    "iteration": self.iteration,
                    "valid_loss": self.stopping.best_loss,
                },
            )

    def _log(self, record: dict[str, Any]) -> None:
        rf.append_metrics(self.run_dir, record)
        if self.board is not None:
            for key, value in record.items():
                if key != "iter" and isinstance(value, int | float):
                    self.board.add_scalar(key, value, record["iter"])
        if self.on_log is not None:
            self.on_log(record)

    def _save(self) -> None:
        rng: dict[str, Any] = {"loss": self.loss_gen.get_state()}
        if self.source is not None:
            rng["batches"] = self.source.state_dict()
        state: dict[str, Any] = {
            "model": self.encoder.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "iteration": self.iteration,
            "elapsed_s": self.elapsed,
            "rng": rng,
        }
        if len(self.algo.modules):  # only then: other runs' checkpoints keep their layout
            state["algo_modules"] = self.algo.modules.state_dict()
        if self.stopping.enabled:
            state["early_stopping"] = self.stopping.state_dict()
        if self.learning.checked_at is not None:
            state["learning_check"] = self.learning.state_dict()
        if self.window.losses:  # a stop's checkpoint, or one off the logging cadence
            state["log_window"] = self.window.state_dict()
        rf.save_checkpoint(self.run_dir, state, keep=self.config.train.keep_checkpoints)

    def _restore(self, state: dict[str, Any]) -> None:
        try:
            self.encoder.load_state_dict(state["model"])
            if len(self.algo.modules):
                self.algo.modules.load_state_dict(state["algo_modules"])
            self.optimizer.load_state_dict(state["optimizer"])
            self.iteration = int(state["iteration"])
            self.elapsed = float(state["elapsed_s"])
            if self.stopping.enabled:
                self.stopping.load_state_dict(state["early_stopping"])
            if "learning_check" in state:
                self.learning.load_state_dict(state["learning_check"])
            if "log_window" in state:
                self.window = _LogWindow.from_state(state["log_window"])
        except (KeyError, RuntimeError, TypeError, ValueError) as exc:
            raise RunError(f"checkpoint of {self.run_dir} does not fit its config: {exc}") from exc
        rng = state.get("rng", {})
        if self.iteration > 0 and "batches" not in rng:
            raise RunError(f"checkpoint of {self.run_dir} lacks its batch generator state")
        if "loss" in rng:
            self.loss_gen.set_state(rng["loss"])

    def _write_metadata(self, status: str) -> None:
        cfg = self.config
        manifest = read_manifest(cfg.data.root)
        records = list_videos(cfg.data.root, "train", self.embodiments)
        counts = {e: sum(r.embodiment == e for r in records) for e in self.embodiments}
        rf.write_metadata(
            self.run_dir,
            {
                "algo": cfg.algo,
                "preset": cfg.preset,
                "status": status,
                "untrained": cfg.train.max_iters == 0,
                "embodiments": self.embodiments,
                "holdout": cfg.data.holdout,
                "dataset": str(Path(cfg.data.root).resolve()),
                "dataset_manifest_sha256": _manifest_hash(cfg.data.root),
                "dataset_image_size": (manifest or {}).get("settings", {}).get("image_size"),
                "train_videos": counts,
                "image_size": cfg.data.image_size,
                "encoder": cfg.model.encoder,
                "init_weights": self.init_weights,
                "precision": self.precision,
                "iterations": self.iteration,
                "model_checkpoint": _relative(rf.model_checkpoint(self.run_dir), self.run_dir),
                "stopped_early": self.stopping.stopped,
                "learning_check": self.learning.metadata(),
                "device": str(self.device),
                "num_threads": torch.get_num_threads(),
                "wall_clock_s": round(self.elapsed, 3),
                "started_at": self.started_at,
                "updated_at": _now(),
                "versions": {
                    "xirl": __version__,
                    "code": code_version(),
                    "torch": torch.__version__,
                    "numpy": np.__version__,
                    "python": platform.python_version(),
                },
            },
        )


@dataclass
class _LogWindow:
    """The iterations since the last metrics record: their losses, frames per video,
    seconds and the data loading's part of them. A checkpoint taken between two records
    (a stop's) keeps it, so the resumed run's next record averages the iterations an
    uninterrupted run's does, not just those after the resume."""

    losses: list[float] = field(default_factory=list)
    frames: list[int] = field(default_factory=list)
    seconds: float = 0.0
    data_s: float = 0.0

    def record(self) -> dict[str, float]:
        return {
            "train/loss": float(np.mean(self.losses)),
            "train/frames_per_video": float(np.mean(self.frames)),
            "train/s_per_iter": round(self.seconds / len(self.losses), 5),
            "train/data_share": round(self.data_s / self.seconds, 4) if self.seconds else 0.0,
        }

    def state_dict(self) -> dict[str, Any]:
        return {
            "losses": list(self.losses),
            "frames": list(self.frames),
            "seconds": self.seconds,
            "data_s": self.data_s,
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> _LogWindow:
        return cls(
            [float(x) for x in state["losses"]],
            [int(x) for x in state["frames"]],
            float(state["seconds"]),
            float(state["data_s"]),
        )


class _EarlyStopping:
    """The lowest valid/loss so far, where it was, and the evaluations since it."""

    def __init__(self, patience: int | None) -> None:
        self.patience = patience
        self.best_loss = math.inf
        self.best_iter = -1
        self.evals_since_best = 0

    @property
    def enabled(self) -> bool:
        return self.patience is not None

    @property
    def stopped(self) -> bool:
        return self.patience is not None and self.evals_since_best >= self.patience

    def update(self, loss: float | None, iteration: int) -> bool:
        """Count one evaluation; True when ``loss`` is a new best (strictly lower)."""
        if loss is None:
            return False
        if loss < self.best_loss:
            self.best_loss, self.best_iter, self.evals_since_best = loss, iteration, 0
            return True
        self.evals_since_best += 1
        return False

    def state_dict(self) -> dict[str, Any]:
        return {
            "best_loss": self.best_loss,
            "best_iter": self.best_iter,
            "evals_since_best": self.evals_since_best,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.best_loss = float(state["best_loss"])
        self.best_iter = int(state["best_iter"])
        self.evals_since_best = int(state["evals_since_best"])


def _relative(path: Path | None, root: Path) -> str | None:
    return None if path is None else path.relative_to(root).as_posix()


def _manifest_hash(root: Path) -> str | None:
    """sha256 of dataset.json: which exact dataset (settings and demos) was used."""
    path = manifest_path(root)
    return file_sha256(path) if path.is_file() else None


def _board(folder: Path) -> Any:
    """A TensorBoard writer when tensorboard is installed (an optional extra), else None."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(str(folder))


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")
