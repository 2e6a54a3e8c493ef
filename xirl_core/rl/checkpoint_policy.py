"""A trained SAC policy as a demo policy: ``xirl collect --policy checkpoint:PATH``.

The XIRL paper made its demos with SAC policies trained on the env reward; this module
turns an RL run of ``train_sac`` into a policy with the interface of the scripted
experts (``reset(env, rng)``, ``act(env) -> action``, ``env`` the unwrapped
SweepToTop env), so ``xirl_core.data.collect`` records its episodes like any other.

``PATH`` is an RL run folder, its ``checkpoints/`` folder or a checkpoint file
(``checkpoints/latest.pt``; a copy of it kept in the run's ``checkpoints/`` folder or
in the run folder works too). The run's ``config.yaml`` gives the embodiment, the
networks and the frame stack. The checkpoint is read with
``torch.load(weights_only=True)``; only the actor is used (not the replay buffer).

The policy acts deterministically (``tanh(mu)``, SAC's evaluation action) on the
observation the agent was trained on: the last ``frame_stack`` state vectors
(``env.state_vector()``), concatenated oldest first, the first state filling the
stack at ``reset`` (``StackStates``). It keeps that stack itself, so ``act`` must be
called once per env step, as the rollout does. The generator passed to ``reset`` is
not used and the expert ``noise`` does not apply: an episode is a function of the
env seed alone.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from xirl_core.checkpoint_files import load_torch_checkpoint
from xirl_core.config.collect import CHECKPOINT_PREFIX, is_checkpoint_policy
from xirl_core.config.rl import RLConfig
from xirl_core.errors import RunError, XirlError
from xirl_core.folder_kinds import RL_RUN, refuse_other_kind
from xirl_core.io import file_sha256
from xirl_core.rl.checkpoint import LATEST
from xirl_core.rl.networks import SquashedGaussianActor
from xirl_core.run_folder import CHECKPOINT_DIR, CONFIG_FILE, read_config


def checkpoint_path(name: str) -> Path:
    """The PATH of ``checkpoint:PATH`` (``~`` expanded)."""
    if not is_checkpoint_policy(name):
        raise XirlError(f"policy {name!r} is not of the form {CHECKPOINT_PREFIX}PATH")
    raw = name.strip()[len(CHECKPOINT_PREFIX) :].strip()
    if not raw:
        raise XirlError(f"{CHECKPOINT_PREFIX}PATH needs a path (an RL run folder)")
    return Path(raw).expanduser()


@dataclass(frozen=True)
class PolicyCheckpoint:
    """Where a checkpoint policy's files are, and the RL run's settings."""

    run_dir: Path  # absolute
    file: Path  # absolute path of the checkpoint file
    config: RLConfig

    @property
    def embodiment(self) -> str:
        return self.config.embodiment

    @property
    def policy_name(self) -> str:
        """The canonical ``--policy`` value: ``checkpoint:`` + the file's absolute path."""
        return f"{CHECKPOINT_PREFIX}{self.file}"

    def digest(self) -> str:
        """sha256 of the checkpoint file (a dataset records which weights made it)."""
        return file_sha256(self.file)


def locate_checkpoint(path: str | Path) -> PolicyCheckpoint:
    """Find the run folder and checkpoint file of ``path`` (a run folder, its
    checkpoints/ folder or a checkpoint file); a ``RunError`` (one line) if it is none."""
    given = Path(path).expanduser()
    if not given.exists():
        raise RunError(f"policy checkpoint {given} does not exist")
    given = given.resolve()
    if given.is_file():
        file = given
        candidates = [given.parent, given.parent.parent]
    elif (given / CONFIG_FILE).is_file():
        file = given / CHECKPOINT_DIR / LATEST
        candidates = [given]
    elif given.name == CHECKPOINT_DIR or (given / LATEST).is_file():
        file = given / LATEST
        candidates = [given.parent]
    else:
        raise RunError(
            f"{given} is not an RL run: it holds no {CONFIG_FILE} (an RL run folder) "
            f"and no {LATEST} (its {CHECKPOINT_DIR}/ folder)"
        )
    run_dir = next((c for c in candidates if (c / CONFIG_FILE).is_file()), None)
    if run_dir is None:
        raise RunError(
            f"{given} is not an RL run: no {CONFIG_FILE} in "
            f"{' or '.join(str(c) for c in candidates)} (expected a train_sac run folder)"
        )
    refuse_other_kind(run_dir, RL_RUN, RunError)
    try:
        config = read_config(run_dir, RL_RUN)
    except Exception as exc:  # XirlError or a pydantic ValidationError
        first = " ".join(str(exc).split())[:200]
        raise RunError(
            f"{run_dir} is not an RL run: its {CONFIG_FILE} is no RL run config ({first})"
        ) from exc
    if not file.is_file():
        raise RunError(f"RL run {run_dir} has no checkpoint {file} (has it trained yet?)")
    return PolicyCheckpoint(run_dir=run_dir, file=file, config=config)


class CheckpointPolicy:
    """The deterministic SAC actor of an RL run, acting on its own stack of states."""

    def __init__(
        self,
        actor: SquashedGaussianActor,
        frame_stack: int,
        embodiment: str,
        state_dim: int,
        name: str = "",
    ) -> None:
        self.actor = actor.eval().requires_grad_(False)
        self.frame_stack = int(frame_stack)
        self.embodiment = embodiment
        self.state_dim = int(state_dim)
        self.name = name
        self._states: deque[np.ndarray] = deque(maxlen=self.frame_stack)
        self._started = False
        self.last_observation: np.ndarray | None = None  # what the last ``act`` saw

    def reset(self, env, rng: np.random.Generator | None = None) -> None:
        """Start an episode at ``env``'s current (reset) state: the stack is emptied and
        the first ``act`` fills it with that state, as ``StackStates`` does."""
        if getattr(env, "embodiment", self.embodiment) != self.embodiment:
            raise XirlError(
                f"policy {self.name or 'checkpoint'} drives the {self.embodiment}; "
                f"it cannot act in a {env.embodiment} env"
            )
        self._states.clear()
        self._started = False
        self.last_observation = None

    def observation(self, env) -> np.ndarray:
        """Push ``env``'s current state and return the stacked observation [k * D]."""
        state = np.asarray(env.state_vector(), dtype=np.float32)
        if state.shape != (self.state_dim,):
            raise XirlError(
                f"policy {self.name or 'checkpoint'} expects {self.state_dim} state values, "
                f"the env gives {state.shape}"
            )
        if not self._started:
            self._states.extend([state] * self.frame_stack)
            self._started = True
        else:
            self._states.append(state)
        return np.concatenate(self._states)

    @torch.no_grad()
    def act(self, env) -> np.ndarray:
        """tanh(mu) of the observation after pushing ``env``'s current state; float32 [A]."""
        self.last_observation = self.observation(env)
        obs = torch.from_numpy(self.last_observation).unsqueeze(0)
        return self.actor.deterministic(obs)[0].numpy().astype(np.float32)


def load_checkpoint_policy(path: str | Path | PolicyCheckpoint) -> CheckpointPolicy:
    """The ``CheckpointPolicy`` of an RL run (``path`` as ``locate_checkpoint`` takes it),
    on the CPU."""
    ckpt = path if isinstance(path, PolicyCheckpoint) else locate_checkpoint(path)
    state = load_torch_checkpoint(ckpt.file)
    try:
        weights = state["agent"]["actor"]
    except (KeyError, TypeError) as exc:
        raise RunError(f"checkpoint {ckpt.file} holds no SAC actor (no {exc})") from exc
    c = ckpt.config
    first = weights.get("net.0.weight")
    if first is None or first.ndim != 2:
        raise RunError(f"checkpoint {ckpt.file} holds no SAC actor (no net.0.weight)")
    obs_dim = int(first.shape[1])
    if obs_dim % c.frame_stack:
        raise RunError(
            f"checkpoint {ckpt.file}: actor input {obs_dim} is not a multiple of the run's "
            f"frame_stack {c.frame_stack}"
        )
    layers = sorted(
        int(k.split(".")[1]) for k in weights if k.startswith("net.") and k.endswith(".weight")
    )
    action_dim = int(weights[f"net.{layers[-1]}.weight"].shape[0]) // 2
    actor = SquashedGaussianActor(
        obs_dim, action_dim, list(c.sac.hidden_sizes), c.sac.log_std_min, c.sac.log_std_max
    )
    try:
        actor.load_state_dict(weights)
    except RuntimeError as exc:
        msg = " ".join(str(exc).split())[:200]
        raise RunError(f"checkpoint {ckpt.file} does not fit the run's networks: {msg}") from exc
    return CheckpointPolicy(
        actor, c.frame_stack, c.embodiment, obs_dim // c.frame_stack, name=ckpt.policy_name
    )
