"""Settings of policy learning (``xirl train-rl``): the SAC agent and the RL run around it.

Two models: ``SACConfig`` (the learner: networks, optimiser, temperature, targets) and
``RLConfig`` (what it learns on: embodiment, reward, steps, envs, evaluation, device).
Defaults are the CPU setting; ``RL_PRESETS`` holds each preset as a layer over them,
as the pretraining presets are (``rl_preset("paper", ...)``: the paper's values;
docs/design/rl.md, "Settings"). Differences of the CPU defaults from the paper, and why:

| field        | cpu     | paper      | why                                                     |
|--------------|---------|------------|---------------------------------------------------------|
| hidden_sizes | 256,256 | 1024,1024  | ~10x fewer flops per update (benchmarks/rl_throughput.py) |
| batch_size   | 256     | 1024       | same                                                    |
| lr           | 3e-4    | 1e-4       | the common SAC rate for 256-wide nets (Haarnoja 2018)   |
| eval_episodes| 10      | 50         | evaluation time; the score is a mean of 1/3 steps       |
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, model_validator

from xirl_core.config.base import XirlConfig
from xirl_core.config.fields import (
    EMBODIMENTS,
    EmbodimentName,
    Seed,
    VariantName,
    canonical_name,
)
from xirl_core.config.layers import deep_merge
from xirl_core.registry import Registry, spoken_list

Device = Literal["cpu", "cuda", "auto"]


# The reward kinds SAC can be paid (``xirl_core.rl.rewards.REWARDS`` implements exactly
# these).
REWARD_KIND_NAMES = Registry.of_names(
    "reward kind",
    ("env", "learned", "learned+env", "debris_height"),
    descriptions={
        "env": "sparse task reward",
        "learned": "reward model on the render of s_t+1",
        "learned+env": "learned + env_reward_weight * env",
        "debris_height": "hand-made: mean debris y",
    },
)
# The kinds that need no reward model: with the algorithms, the names ``--reward`` takes.
BUILT_IN_REWARDS: tuple[str, ...] = ("env", "debris_height")


def _reward_kind(value: Any) -> str:
    return REWARD_KIND_NAMES.canonical(value, fold_case=True)


def _hidden_sizes(value: Any) -> list[int]:
    if isinstance(value, str):
        value = [part for part in value.split(",") if part.strip()]
    if not isinstance(value, list | tuple) or not value:
        raise ValueError(f"expected a non-empty list of layer widths (e.g. 256,256), got {value!r}")
    try:
        sizes = [int(v) for v in value]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"layer widths must be integers, got {value!r}") from exc
    if any(s < 1 or s > 65536 for s in sizes):
        raise ValueError(f"layer widths must be in [1, 65536], got {sizes}")
    return sizes


RewardKind = Annotated[str, BeforeValidator(_reward_kind)]
HiddenSizes = Annotated[list[int], BeforeValidator(_hidden_sizes)]


class SACConfig(XirlConfig):
    """The soft actor-critic learner (Haarnoja et al. 2018, with a learned temperature)."""

    hidden_sizes: HiddenSizes = Field(
        default_factory=lambda: [256, 256],
        description="Hidden layer widths of the actor and of each critic (paper: 1024,1024).",
    )
    batch_size: int = Field(
        256, ge=1, le=65536, description="Transitions per update (paper: 1024)."
    )
    buffer_size: int = Field(
        1_000_000, ge=1, description="Replay capacity in transitions (paper: 1e6)."
    )
    lr: float = Field(
        3e-4,
        gt=0.0,
        le=1.0,
        description="Adam learning rate of actor, critics and temperature (paper: 1e-4).",
    )
    adam_betas: tuple[float, float] = Field(
        (0.9, 0.999), description="Adam betas of the three optimisers (paper: 0.9,0.999)."
    )
    init_temperature: float = Field(
        0.1, gt=0.0, description="Initial entropy temperature alpha (paper: 0.1)."
    )
    learn_temperature: bool = Field(
        True, description="Tune alpha towards target_entropy (paper: true)."
    )
    target_entropy: float | None = Field(
        None, description="Entropy target of the temperature loss; none = -(action dims)."
    )
    log_std_min: float = Field(-5.0, description="Lower end of the actor's log-std range.")
    log_std_max: float = Field(2.0, description="Upper end of the actor's log-std range.")
    discount: float = Field(0.99, ge=0.0, le=1.0, description="Discount gamma (paper: 0.99).")
    tau: float = Field(
        0.005, gt=0.0, le=1.0, description="Polyak rate of the target critics (paper: 0.005)."
    )
    critic_target_update_every: int = Field(
        2, ge=1, description="Soft-update the target critics every this many updates (paper: 2)."
    )
    actor_update_every: int = Field(
        1, ge=1, description="Update actor and temperature every this many updates (ref code: 1)."
    )
    precision: Literal["auto", "fp32", "bf16"] = Field(
        "auto",
        description="Arithmetic of the networks' forward and backward passes during updates: "
        "bf16 (autocast; parameters, Adam, losses and log-probs stay fp32), fp32, or auto "
        "(bf16 on a CPU with bf16 matrix units, fp32 elsewhere; reference: fp32).",
    )

    @model_validator(mode="after")
    def _check_ranges(self) -> SACConfig:
        low, high = self.log_std_min, self.log_std_max
        if not low < high:
            raise ValueError(f"log_std_min ({low}) must be below log_std_max ({high})")
        if not all(0.0 <= b < 1.0 for b in self.adam_betas):
            raise ValueError(f"adam_betas must lie in [0, 1), got {list(self.adam_betas)}")
        return self


# The presets, each a layer over the defaults (docs/design/rl.md, "Settings"). cpu: the
# defaults' SAC at one update per env step, as the reference (it reached the reference's
# env-reward curve, where half an update per step fell behind by 5-15 return); 2000
# random steps fill the buffer enough; 20 evaluation episodes keep the curves' noise
# below the seeds'. cpu-small: the first cpu recipe, half an update per step (about 100
# updates/s on a CPU: twice the env steps per second, learning slower per step). paper:
# the reference's SAC and its 50 evaluation episodes.
_CPU_RUN = {"seed_steps": 2000, "eval_episodes": 20}  # both cpu presets
RL_PRESETS: Registry[dict[str, Any]] = Registry(
    "preset",
    {
        "cpu": {**_CPU_RUN, "updates_per_step": 1.0},
        "cpu-small": {**_CPU_RUN, "updates_per_step": 0.5},
        "paper": {
            "sac": {"hidden_sizes": [1024, 1024], "batch_size": 1024, "lr": 1e-4},
            "eval_episodes": 50,
        },
    },
    descriptions={
        "paper": "the paper's SAC",
        "cpu-small": "the first cpu recipe: half an update per env step",
    },
)


class RLConfig(XirlConfig):
    """One SAC run on one embodiment's SweepToTop state env with one reward."""

    embodiment: EmbodimentName = Field(
        description=f"Embodiment that learns ({', '.join(EMBODIMENTS)})."
    )
    preset: Literal["paper", "cpu", "cpu-small"] | None = Field(
        None,
        description="The preset the settings came from "
        f"({spoken_list(RL_PRESETS.names())}), as recorded.",
    )
    variant: VariantName = Field(
        "TestLayout", description="X-MAGICAL task variant of training and evaluation envs."
    )
    reward: RewardKind = Field("env", description=f"Reward kind: {REWARD_KIND_NAMES.spoken()}.")
    reward_run: Path | None = Field(
        None,
        description="Pretrain run folder whose reward model (load_reward) the learned kinds "
        "use, unless train_sac is given a model.",
    )
    env_reward_weight: float = Field(
        1.0, ge=0.0, description="Weight of the sparse env reward added by learned+env."
    )
    steps: int = Field(
        100_000,
        ge=1,
        description="Env transitions in all (summed over envs); any number: the last "
        "step of the envs keeps only the transitions up to it.",
    )
    seed_steps: int = Field(
        5000,
        ge=0,
        description="First transitions taken with uniform random actions, before "
        "any update (paper: 5000).",
    )
    num_envs: int = Field(
        8,
        ge=1,
        le=256,
        description="Training envs stepped together (one reward-model call "
        "per step of all of them).",
    )
    updates_per_step: float = Field(
        1.0, gt=0.0, le=64.0, description="SAC updates per single-env transition (paper: 1)."
    )
    frame_stack: int = Field(
        3, ge=1, le=64, description="State vectors concatenated into one observation (paper: 3)."
    )
    max_episode_steps: int | None = Field(
        None,
        ge=1,
        description="Episode length; none = the benchmark's horizon (100, longstick 50).",
    )
    eval_every: int = Field(
        5000, ge=1, description="Evaluate every this many env transitions (paper: 5000)."
    )
    eval_episodes: int = Field(
        10, ge=1, le=1000, description="Episodes per evaluation, deterministic actions (paper: 50)."
    )
    eval_videos: int = Field(
        2,
        ge=0,
        le=50,
        description="Evaluation episodes recorded as videos/step_<step>_ep<j>.mp4 at each "
        "evaluation (the first ones); 0 = none.",
    )
    video_size: int = Field(
        128, ge=16, le=1024, description="Side of the evaluation videos' frames, in pixels."
    )
    log_every: int = Field(
        1000, ge=1, description="Write train/ metrics every this many env transitions."
    )
    # 5000, with each evaluation: a hard kill loses at most that many transitions. Saving
    # the buffer took 1.7 us a transition (0.86 s at 500k, a local disk), about 1% of a
    # 500k-step CPU run at 100 env steps/s, against 0.5% every 10k.
    checkpoint_every: int = Field(
        5000,
        ge=1,
        description="Save checkpoints/latest.pt (and the replay buffer) every "
        "this many env transitions.",
    )
    device: Device = Field("auto", description="Torch device: cpu, cuda or auto (cuda if any).")
    # 1 by default: measured on a shared 2-core machine, 2 threads gained ~1.3x when
    # idle but fell ~100x (OpenMP spin-waits) when another process held the cores.
    torch_threads: int = Field(
        1, ge=0, le=1024, description="torch.set_num_threads; 0 leaves torch's default."
    )
    seed: Seed = Field(0, description="Seed of envs, networks, exploration and sampling.")
    sac: SACConfig = Field(default_factory=SACConfig, description="The SAC learner.")

    def fingerprint(self, resumable: frozenset[str] | None = None) -> dict[str, Any]:
        """Flattened settings that a resumed run must share (``RESUMABLE_FIELDS`` left out)."""
        return super().fingerprint(RESUMABLE_FIELDS if resumable is None else resumable)


# The fields a resumed run may change: they alter how it runs, not what it learns.
RESUMABLE_FIELDS: frozenset[str] = frozenset(
    {
        "steps",
        "eval_every",
        "log_every",
        "checkpoint_every",
        "device",
        "torch_threads",
        "reward_run",
        "eval_videos",
        "video_size",
    }
)


# Paper RL steps per embodiment (docs/design/rl.md; mediumstick: the code's 250k).
PAPER_STEPS: dict[str, int] = {
    "longstick": 75_000,
    "mediumstick": 250_000,
    "shortstick": 500_000,
    "gripper": 500_000,
}


def rl_preset_layer(name: str, embodiment: str) -> dict[str, Any]:
    """The settings preset ``name`` gives an RL run of ``embodiment``, as a config layer:
    ``RL_PRESETS[name]`` with the paper's steps for the embodiment (the budget the
    paper's curves are read at) and the names recorded."""
    # An UnknownNameError is an XirlError too.
    name = RL_PRESETS.canonical(name, fold_case=True)
    emb = canonical_name("embodiment", embodiment, list(PAPER_STEPS))
    own = {"embodiment": emb, "preset": name, "steps": PAPER_STEPS[emb]}
    return deep_merge(own, RL_PRESETS[name])


def rl_preset(name: str, embodiment: str, **overrides: Any) -> RLConfig:
    """A named RLConfig (``rl_preset_layer``); ``overrides`` are further fields,
    validated like the rest."""
    return RLConfig.model_validate({**rl_preset_layer(name, embodiment), **overrides})
