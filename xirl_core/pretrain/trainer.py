"""``pretrain``: train an encoder with a representation algorithm, resumably.

One shared loop for every algorithm (``xirl_core.algos``): draw a batch (videos mixed
across the training embodiments, the algorithm's frame sampler, per-video
augmentation), ``algorithm.compute_loss`` with the encoder in training mode, an Adam
step on the encoder and the algorithm's own modules. The run folder
(``xirl_core.run_folder``, ``checkpoints.py``) gets the resolved config, the metadata, a metrics
record every ``log_every`` iterations (``train/loss``, the mean since the last record)
and every ``eval_every`` (``valid/loss`` on fixed un-augmented valid batches, encoder
in eval mode), and a checkpoint every ``checkpoint_every`` and at the end.

Early stopping (``train.early_stopping_patience``, ``early_stopping.py``): a new lowest
``valid/loss`` is the run's model (``checkpoints/best.pt``); ``patience`` evaluations
in a row without one end the training. An evaluation that says the encoder is not
learning (``xirl_core.pretrain.learning_check``) is never a best; from
``train.learning_check_after`` on, it also gets one warning line (when the run turns
so), and the verdict goes into metadata.json (``learning_check``, ``metadata.py``).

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

Nothing is written before every input has been read (``checks.py``: the cheap checks,
then ``_Trainer.prepare``), so a bad input leaves the folder as it was. One process at
a time trains in a folder: it is claimed under its lock (``xirl_core.folder_lock``),
held to the end of training. The claim, the steps under stop requests and the caller's
torch state are the frame it shares with SAC (``xirl_core.training_session``).
"""

from __future__ import annotations

import functools
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from xirl_core import encoder_runs
from xirl_core.algos.base import Algorithm
from xirl_core.config.base import absolute_paths
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.data.frame_cache import FrameCache
from xirl_core.data.samplers import make_frame_sampler
from xirl_core.devices import resolve_device
from xirl_core.encoder_runs import build_encoder
from xirl_core.errors import RunError
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.models.precision import FastEncoder, resolve_precision
from xirl_core.pretrain import checkpoints as ckpt
from xirl_core.pretrain.batches import BatchSource
from xirl_core.pretrain.checks import check_folder, preflight, training_embodiments
from xirl_core.pretrain.early_stopping import EarlyStopping
from xirl_core.pretrain.factory import (
    build_algorithm,
    build_augment,
    build_optimizer,
    init_weights_note,
    initialise_encoder,
)
from xirl_core.pretrain.learning_check import LearningCheck, not_learning
from xirl_core.pretrain.log_window import LogWindow
from xirl_core.pretrain.metadata import run_metadata
from xirl_core.pretrain.validation import Validator
from xirl_core.run_folder import (
    CHECKPOINT_DIR,
    CONFIG_FILE,
    append_metrics,
    read_metadata,
    truncate_metrics,
    write_metadata,
)
from xirl_core.training_session import caller_torch_state, claimed_folder, run_steps

TENSORBOARD_DIR = "tensorboard"  # {run}/tensorboard/: event files, when tensorboard is installed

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
    preflight(config, run)
    if on_start is not None:
        on_start()
    threads = config.train.num_threads or len(os.sched_getaffinity(0))
    with caller_torch_state(threads):
        trainer = _Trainer(config, run, on_log, on_note)
        trainer.prepare()
        claim = functools.partial(_claim_folder, run, config, trainer.checkpoint, trainer.corrupt)
        with claimed_folder(run, "pretrain", claim):
            trainer.run()
    return run


def write_untrained_run(config: PretrainConfig, out_dir: Path) -> Path:
    """A run folder of the same encoder, initialised with the same seed, never trained
    (``max_iters`` 0): the control that shows what training adds."""
    untrained = config.model_copy(
        update={"train": config.train.model_copy(update={"max_iters": 0})}
    )
    return pretrain(PretrainConfig.model_validate(untrained.to_dict()), out_dir)


def _claim_folder(
    run: Path, config: PretrainConfig, read: Path | None, corrupt: list[tuple[Path, str]]
) -> None:
    """Under the folder's lock: write (or update) config.yaml and drop the ``corrupt``
    checkpoints the resume fell back past (else the newest name would still be a file
    that does not load). ``check_folder`` ran before the inputs were read, the newest
    checkpoint ``read`` among them; another process may have trained in the folder
    since, so both are checked again here, before anything is written."""
    check_folder(run, config)
    if encoder_runs.latest_checkpoint(run) != read:
        raise RunError(
            f"another process trained in {run} while this one read its inputs; "
            "run the command again to resume from its new checkpoint"
        )
    config.save_yaml(run / CONFIG_FILE)
    for path, _reason in corrupt:
        path.unlink(missing_ok=True)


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
        self.stopping = EarlyStopping(config.train.early_stopping_patience)
        self.learning = LearningCheck(config.train.learning_check_after)
        self.source: BatchSource | None = None
        self.validator: Validator | None = None
        self.iteration = 0
        self.start = 0  # the iteration this call starts from (a resume's checkpoint)
        self.resumed = False
        self.elapsed = 0.0
        self.window = LogWindow()
        self.init_weights = "random"
        self.checkpoint: Path | None = None  # the newest file when ``prepare`` looked
        self.resumed_from: Path | None = None  # the newest that loads, resumed from
        self.corrupt: list[tuple[Path, str]] = []  # newer ones that do not, with why
        self.board: Any = None  # made by ``run``: its folder is part of the run folder
        try:  # a resumed run keeps its initial weights (write_metadata: its started_at)
            previous = read_metadata(run, PRETRAINING_RUN)
            self.init_weights = previous.get("init_weights", self.init_weights)
        except RunError:
            pass

    def prepare(self) -> None:
        """Read the checkpoint (or the initial weights) and decode the frames, train
        and valid, writing nothing: a corrupt frame fails here, before the folder is
        claimed. Decoding is the slow part, done once, for ``run`` to train on."""
        cfg = self.config
        self.checkpoint = encoder_runs.latest_checkpoint(self.run_dir)
        found = ckpt.newest_readable_checkpoint(self.run_dir, self.device)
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
            self.board = _board(self.run_dir / TENSORBOARD_DIR)
        truncate_metrics(self.run_dir, PRETRAINING_RUN, self.iteration)
        self._write_metadata("running")
        if self.iteration == 0 and self.validator.active:
            self._log_evaluation()
        if self.source is not None:
            self._train_mode()
            run_steps(self)
        if self.iteration > self.start or not self.resumed:  # else its bytes stay as they are
            self._save()
        if self.stopping.stopped:
            self.on_note(
                f"stopped early at iteration {self.iteration}: no lower valid/loss in "
                f"{self.stopping.patience} evaluations; the run's model is "
                f"{CHECKPOINT_DIR}/{encoder_runs.BEST_CHECKPOINT} "
                f"(iteration {self.stopping.best_iter}, "
                f"valid/loss {self.stopping.best_loss:.4g})"
            )
        self._write_metadata("finished")
        if self.board is not None:
            self.board.close()

    # -- the steps ``run_steps`` drives ------------------------------------------------
    def done(self) -> bool:
        return self.iteration >= self.config.train.max_iters or self.stopping.stopped

    def step(self) -> None:
        """One iteration: a batch, a loss, an Adam step; its record and evaluation when
        due (logging, evaluation and saving are not timed)."""
        assert self.source is not None and self.validator is not None
        train, window = self.config.train, self.window
        tick = time.perf_counter()
        batch = self.source.next(self.device)
        window.data_s += time.perf_counter() - tick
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
        took = time.perf_counter() - tick
        self.elapsed += took
        window.seconds += took
        last = self.iteration == train.max_iters
        if self.iteration % train.log_every == 0 or last:
            time_s = round(self.elapsed, 3)
            self._log({"iter": self.iteration, **window.record(), "time_s": time_s})
            self.window = LogWindow()
        if self.validator.active and (self.iteration % train.eval_every == 0 or last):
            self._log_evaluation()
            self._train_mode()

    def save_due(self) -> bool:
        return self.iteration % self.config.train.checkpoint_every == 0

    def save(self) -> None:
        self._save()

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
            ckpt.save_best(
                self.run_dir,
                {
                    "model": self.encoder.state_dict(),
                    "iteration": self.iteration,
                    "valid_loss": self.stopping.best_loss,
                },
            )

    def _log(self, record: dict[str, Any]) -> None:
        append_metrics(self.run_dir, record)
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
        ckpt.save_checkpoint(self.run_dir, state, keep=self.config.train.keep_checkpoints)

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
                self.window = LogWindow.from_state(state["log_window"])
        except (KeyError, RuntimeError, TypeError, ValueError) as exc:
            raise RunError(f"checkpoint of {self.run_dir} does not fit its config: {exc}") from exc
        rng = state.get("rng", {})
        if self.iteration > 0 and "batches" not in rng:
            raise RunError(f"checkpoint of {self.run_dir} lacks its batch generator state")
        if "loss" in rng:
            self.loss_gen.set_state(rng["loss"])

    def _write_metadata(self, status: str) -> None:
        metadata = run_metadata(
            self.config,
            self.run_dir,
            status=status,
            embodiments=self.embodiments,
            init_weights=self.init_weights,
            precision=self.precision,
            iterations=self.iteration,
            stopped_early=self.stopping.stopped,
            learning_check=self.learning.metadata(),
            device=str(self.device),
            wall_clock_s=self.elapsed,
        )
        write_metadata(self.run_dir, metadata)


def _board(folder: Path) -> Any:
    """A TensorBoard writer when tensorboard is installed (an optional extra), else None."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(str(folder))
