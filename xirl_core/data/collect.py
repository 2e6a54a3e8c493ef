"""``collect``: generate a dataset of demos per embodiment, resumably and in parallel.

Demo ``i`` of an embodiment is the first kept episode among attempts 0, 1, ... of
that demo, each seeded by ``attempt_seeds(seed, embodiment, i, attempt)``; its split is
``split_of(seed, i, valid_fraction)``. Each demo is thus a pure function of the
generator settings, so the files do not depend on the number of workers, on the order
in which demos finish, or on interruptions: a rerun keeps the complete demos and
produces the missing ones.

Policies: ``scripted`` and ``random`` (``xmagical.experts.make_policy``, a fresh one per
attempt) or ``checkpoint:PATH``, a trained SAC policy (``xirl_core.rl.checkpoint_policy``),
found once, up front (``resolve_policy``: a config reads no file), then hashed and
loaded once in this process before anything is written, and loaded once per worker
process on its first demo. Only ``random`` keeps unsolved episodes.
"""

from __future__ import annotations

import multiprocessing
import shutil
import signal
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import gymnasium as gym

from xirl_core.config.base import settings_diff
from xirl_core.config.collect import CollectConfig, is_checkpoint_policy
from xirl_core.config.fields import SPLITS
from xirl_core.data.manifest import (
    build_manifest,
    manifest_path,
    read_manifest,
    write_manifest,
)
from xirl_core.data.rollout import make_collect_env, run_episode
from xirl_core.data.seeding import attempt_seeds, split_of
from xirl_core.data.store import FAILED_DIR, DemoInfo, DemoStore, FailedDemo
from xirl_core.errors import CollectError
from xirl_core.folder_kinds import DATASET, NAMED, folder_kind
from xirl_core.folder_lock import folder_lock
from xirl_core.io import is_temp_name
from xirl_core.orphans import exit_with_parent
from xmagical.experts import Policy, make_policy

if TYPE_CHECKING:
    from xirl_core.rl.checkpoint_policy import PolicyCheckpoint

# The random baseline is a diagnostic: its episodes are the point, solved or not.
POLICIES_KEEPING_FAILURES = frozenset({"random"})
# pymunk and OpenCV hold native state that fork would copy mid-use; spawn starts clean.
MP_CONTEXT = "spawn"
LOCK_NAME = ".collect.lock"


@dataclass(frozen=True)
class GeneratorSpec:
    """Plain arguments of one demo's generation (what workers receive)."""

    root: str
    fmt: str
    seed: int
    valid_fraction: float
    view: str
    variant: str
    image_size: int
    policy: str
    noise: float
    max_steps: int
    max_attempts: int
    after_solved: int = 0

    @classmethod
    def from_config(cls, config: CollectConfig) -> GeneratorSpec:
        return cls(
            root=str(config.out),
            fmt=config.format,
            seed=config.seed,
            valid_fraction=config.valid_fraction,
            view=config.view,
            variant=config.variant,
            image_size=config.image_size,
            policy=config.policy,
            noise=config.noise,
            max_steps=config.max_steps,
            max_attempts=config.max_attempts,
            after_solved=config.after_solved,
        )


@dataclass(frozen=True)
class DemoEvent:
    """One demo settled: ``kept`` (written, or found complete) or ``failed`` (given up)."""

    embodiment: str
    index: int
    split: str
    status: Literal["kept", "failed"]
    attempts: int
    length: int | None  # T in steps; None for a failed demo
    solved: bool
    from_disk: bool  # True when a previous run had already settled it


@dataclass(frozen=True)
class CollectSummary:
    """What ``collect_dataset`` did, plus the manifest it wrote."""

    root: Path
    manifest: dict[str, Any]
    generated: int  # demos settled by this run (kept or failed)
    resumed: int  # demos a previous run had settled
    stale_removed: int  # temporary entries of a crashed run that were deleted

    def stats(self, embodiment: str, split: str = "total") -> dict[str, Any]:
        """Counts and length statistics of one embodiment (``split``: train, valid, total)."""
        return self.manifest["embodiments"][embodiment][split]


class DemoGenerator:
    """Runs the attempts of single demos and writes them; keeps one env per embodiment."""

    def __init__(self, spec: GeneratorSpec, checkpoint_policy: Policy | None = None) -> None:
        """``checkpoint_policy``: the spec's checkpoint policy, loaded already (else it
        is loaded on first use)."""
        self.spec = spec
        self.store = DemoStore(Path(spec.root), spec.fmt)
        self._envs: dict[str, gym.Env] = {}
        self._checkpoint_policy = checkpoint_policy

    def _env(self, embodiment: str) -> gym.Env:
        env = self._envs.get(embodiment)
        if env is None:
            s = self.spec
            env = make_collect_env(embodiment, s.view, s.variant, s.max_steps, s.image_size)
            self._envs[embodiment] = env
        return env

    def _policy(self, embodiment: str) -> Policy:
        """The policy of one attempt: a fresh expert, or the checkpoint policy loaded on
        first use (its ``reset`` starts each episode afresh)."""
        s = self.spec
        if not is_checkpoint_policy(s.policy):
            return make_policy(s.policy, embodiment, s.noise)
        if self._checkpoint_policy is None:
            # Imported here: torch is needed by checkpoint policies only.
            from xirl_core.rl.checkpoint_policy import checkpoint_path, load_checkpoint_policy

            self._checkpoint_policy = load_checkpoint_policy(checkpoint_path(s.policy))
        policy = self._checkpoint_policy
        if getattr(policy, "embodiment", embodiment) != embodiment:
            raise CollectError(
                f"policy {s.policy} is a {policy.embodiment} policy; it cannot collect "
                f"{embodiment} demos"
            )
        return policy

    def generate(self, embodiment: str, index: int) -> DemoEvent:
        """Try up to ``max_attempts`` episodes; write the first kept one, else a failure."""
        s = self.spec
        split = split_of(s.seed, index, s.valid_fraction)
        env = self._env(embodiment)
        keep_any = s.policy in POLICIES_KEEPING_FAILURES
        for attempt in range(s.max_attempts):
            seeds = attempt_seeds(s.seed, embodiment, index, attempt)
            policy = self._policy(embodiment)
            episode = run_episode(
                env,
                policy,
                env_seed=seeds.env_seed,
                policy_rng=seeds.policy_rng(),
                view=s.view,
                image_size=s.image_size,
                after_solved=s.after_solved,
            )
            if episode.solved or keep_any:
                info = DemoInfo(
                    embodiment=embodiment,
                    index=index,
                    split=split,
                    attempts=attempt + 1,
                    length=episode.length,
                    solved=episode.solved,
                )
                self.store.write_demo(info, episode)
                return _kept_event(info, from_disk=False)
        failed = FailedDemo(embodiment, index, split, s.max_attempts)
        self.store.write_failed(failed)
        return _failed_event(failed, from_disk=False)

    def close(self) -> None:
        for env in self._envs.values():
            env.close()
        self._envs.clear()


def _kept_event(info: DemoInfo, from_disk: bool) -> DemoEvent:
    return DemoEvent(
        embodiment=info.embodiment,
        index=info.index,
        split=info.split,
        status="kept",
        attempts=info.attempts,
        length=info.length,
        solved=info.solved,
        from_disk=from_disk,
    )


def _failed_event(failed: FailedDemo, from_disk: bool) -> DemoEvent:
    return DemoEvent(
        embodiment=failed.embodiment,
        index=failed.index,
        split=failed.split,
        status="failed",
        attempts=failed.attempts,
        length=None,
        solved=False,
        from_disk=from_disk,
    )


# -- worker processes ------------------------------------------------------------------
_WORKER: DemoGenerator | None = None


def _init_worker(spec: GeneratorSpec) -> None:
    global _WORKER
    import cv2

    # A collect killed outright would leave its workers generating demos under pid 1.
    exit_with_parent(signal.SIGTERM)

    cv2.setNumThreads(1)  # one process per core already; more threads only contend
    if is_checkpoint_policy(spec.policy):  # the actor's forward passes, likewise
        import torch

        torch.set_num_threads(1)
    _WORKER = DemoGenerator(spec)


def _run_in_worker(embodiment: str, index: int) -> DemoEvent:
    if _WORKER is None:  # pragma: no cover - the initializer always runs first
        raise RuntimeError("worker not initialised")
    return _WORKER.generate(embodiment, index)


# -- the folder ------------------------------------------------------------------------
def _make_writable_folder(root: Path) -> None:
    if root.exists() and not root.is_dir():
        raise CollectError(f"output path {root} exists and is not a folder")
    try:
        root.mkdir(parents=True, exist_ok=True)
        probe = root / f"{LOCK_NAME}.probe"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise CollectError(f"cannot write to {root}: {exc.strerror or exc}") from exc


def _wipe_dataset(root: Path) -> None:
    """Delete what a collect run writes (only that: other files in the folder stay)."""
    for name in (*SPLITS, FAILED_DIR):
        if (root / name).is_dir():
            shutil.rmtree(root / name)
    manifest_path(root).unlink(missing_ok=True)


def _check_or_wipe(root: Path, settings: dict[str, Any], overwrite: bool) -> None:
    if overwrite:
        _wipe_dataset(root)
        return
    old = read_manifest(root)
    if old is None:
        if any((root / s).is_dir() and any((root / s).iterdir()) for s in SPLITS):
            raise CollectError(
                f"{root} holds demos but no dataset.json (not made by xirl collect); "
                "choose another folder or set overwrite (--overwrite) to replace them"
            )
        own = {LOCK_NAME, FAILED_DIR, *SPLITS}  # what a collect writes (and a crash leaves)
        if any(p.name not in own and not is_temp_name(p.name) for p in root.iterdir()):
            raise CollectError(
                f"{root} is not empty and is not a dataset (no dataset.json); choose another "
                "folder or set overwrite (--overwrite) to write the dataset beside its files"
            )
        return
    diff = settings_diff(old["settings"], settings)
    if diff:
        raise CollectError(
            f"dataset {root} was collected with other settings ({'; '.join(diff)}); "
            "choose another folder or set overwrite (--overwrite) to replace it"
        )


def resolve_policy(config: CollectConfig) -> tuple[CollectConfig, PolicyCheckpoint | None]:
    """The up-front check of a checkpoint policy (once per command; nothing else is done
    for the other policies): its RL run and checkpoint file are found (a ``RunError``,
    one line, if PATH is none), and the config comes back with the policy as
    ``checkpoint:`` + the file's absolute path and, unless it names embodiments, the
    run's embodiment; other embodiments are refused (a ``CollectError``)."""
    if not is_checkpoint_policy(config.policy):
        return config, None
    # Imported here: it brings in torch, which the other policies never need.
    from xirl_core.rl.checkpoint_policy import checkpoint_path, locate_checkpoint

    ckpt = locate_checkpoint(checkpoint_path(config.policy))
    embodiments = config.embodiments
    if "embodiments" not in config.model_fields_set:  # the run's, by default
        embodiments = [ckpt.embodiment]
    if list(embodiments) != [ckpt.embodiment]:
        raise CollectError(
            f"RL run {ckpt.run_dir} is a {ckpt.embodiment} policy: it can collect "
            f"{ckpt.embodiment} only, not {','.join(embodiments)} "
            f"(set embodiments to {ckpt.embodiment} or leave them out)"
        )
    update = {"policy": ckpt.policy_name, "embodiments": list(embodiments)}
    return config.model_copy(update=update), ckpt


def _load_policy(checkpoint: PolicyCheckpoint | None) -> Policy | None:
    """Load a checkpoint policy once before anything is written, so a damaged file fails
    up front (workers load their own)."""
    if checkpoint is None:
        return None
    from xirl_core.rl.checkpoint_policy import load_checkpoint_policy

    return load_checkpoint_policy(checkpoint)


# -- the command -----------------------------------------------------------------------
def collect_dataset(
    config: CollectConfig,
    on_event: Callable[[DemoEvent], None] | None = None,
    checkpoint: PolicyCheckpoint | None = None,
) -> CollectSummary:
    """Collect ``config.num_demos`` demos per embodiment into ``config.out``.

    Complete demos already in the folder are kept (and reported with
    ``from_disk=True``), stale temporary entries are removed, the missing demos are
    generated on ``config.workers`` processes, and ``dataset.json`` is rewritten from
    what is on disk. ``on_event`` is called in the calling process once per demo.
    ``checkpoint``: what ``resolve_policy`` returned for ``config`` when the caller ran
    it already (else it is run here).
    """
    root = Path(config.out)
    kind = folder_kind(root)
    if kind not in (None, DATASET):  # even with --overwrite: it is no dataset to replace
        raise CollectError(f"{root} is {NAMED[kind]}, not a dataset; collect into another folder")
    if checkpoint is None:
        config, checkpoint = resolve_policy(config)
    policy = _load_policy(checkpoint)
    settings = config.generator_settings(None if checkpoint is None else checkpoint.digest())
    _make_writable_folder(root)
    with folder_lock(root, "collect", name=LOCK_NAME):  # one collect per dataset folder
        _check_or_wipe(root, settings, config.overwrite)
        spec = GeneratorSpec.from_config(config)
        store = DemoStore(root, spec.fmt)
        stale = store.remove_stale_temps()
        demos, failed = store.scan()
        # Written first, so that a crash leaves a folder that a rerun recognises as its own.
        write_manifest(root, build_manifest(settings, demos, failed, config.embodiments))

        emit = on_event or (lambda event: None)
        todo: list[tuple[str, int]] = []
        resumed = 0
        for emb in config.embodiments:
            for i in range(config.num_demos):
                split = split_of(spec.seed, i, spec.valid_fraction)
                if store.is_complete(split, emb, i):
                    emit(_kept_event(store.read_info(split, emb, i), from_disk=True))
                    resumed += 1
                elif store.is_failed(emb, i):
                    emit(_failed_event(store.read_failed(emb, i), from_disk=True))
                    resumed += 1
                else:
                    todo.append((emb, i))

        if config.workers == 1 or len(todo) <= 1:
            generator = DemoGenerator(spec, policy)
            try:
                for emb, i in todo:
                    emit(generator.generate(emb, i))
            finally:
                generator.close()
        else:
            _run_pool(spec, todo, min(config.workers, len(todo)), emit)

        demos, failed = store.scan()
        manifest = build_manifest(settings, demos, failed, config.embodiments)
        write_manifest(root, manifest)
    return CollectSummary(root, manifest, len(todo), resumed, stale)


def _run_pool(
    spec: GeneratorSpec,
    todo: list[tuple[str, int]],
    workers: int,
    emit: Callable[[DemoEvent], None],
) -> None:
    context = multiprocessing.get_context(MP_CONTEXT)
    with ProcessPoolExecutor(workers, context, _init_worker, (spec,)) as pool:
        pending: set[Future[DemoEvent]] = {pool.submit(_run_in_worker, e, i) for e, i in todo}
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    emit(future.result())  # re-raises a worker's exception here
        except BaseException:
            for future in pending:
                future.cancel()
            raise
