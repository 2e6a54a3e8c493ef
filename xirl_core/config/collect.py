"""Settings of ``xirl collect``: which demos to generate, how, and where to write them.

``policy`` is a name of ``xmagical.experts.POLICIES`` or ``checkpoint:PATH``, a trained
SAC policy (``xirl_core.rl.policy_player``). A checkpoint is checked here (the path
exists, is an RL run with a checkpoint) and stored as ``checkpoint:`` + the absolute
path of its checkpoint file; it collects its run's embodiment only, which is also the
default of ``embodiments`` then.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, ValidationInfo, field_validator, model_validator

from xirl_core.config.base import XirlConfig
from xirl_core.config.fields import (
    EMBODIMENTS,
    EmbodimentList,
    ImageSize,
    Seed,
    VariantName,
    View,
)
from xirl_core.registry import Registry
from xmagical import PHYSICS_VERSION
from xmagical.experts import POLICIES

CHECKPOINT_PREFIX = "checkpoint:"  # see xirl_core.rl.policy_player

# What ``policy`` takes: the benchmark's policies and a trained SAC policy.
POLICY_NAMES = Registry.of_names(
    "policy",
    [*POLICIES, f"{CHECKPOINT_PREFIX}PATH"],
    descriptions={
        "scripted": "the embodiment's expert; keeps solved demos only",
        "random": "keeps every episode",
        f"{CHECKPOINT_PREFIX}PATH": "the deterministic SAC policy of the RL run folder PATH, "
        "for its embodiment only; keeps solved demos only",
    },
)


def is_checkpoint_policy(value: Any) -> bool:
    """Whether a policy value names a trained SAC policy (``checkpoint:PATH``)."""
    return isinstance(value, str) and value.strip().lower().startswith(CHECKPOINT_PREFIX)


def locate_policy_checkpoint(value: str):
    """The ``PolicyCheckpoint`` of a ``checkpoint:PATH`` value; ValueError (one line) if
    PATH is no RL run with a checkpoint."""
    # Imported here: it brings in torch, which the other policies never need.
    from xirl_core.errors import XirlError
    from xirl_core.rl.policy_player import checkpoint_path, locate_checkpoint

    try:
        return locate_checkpoint(checkpoint_path(value))
    except XirlError as exc:
        raise ValueError(str(exc)) from None


def _policy(value: Any) -> str:
    if is_checkpoint_policy(value):
        return locate_policy_checkpoint(value).policy_name
    return POLICY_NAMES.canonical(value, fold_case=True)


PolicyName = Annotated[str, BeforeValidator(_policy)]
VideoFormat = Literal["png", "mp4"]

# Settings that do not change what a demo contains: a dataset folder may be resumed or
# extended with other values of these (and with other embodiments).
RUN_ONLY_FIELDS: frozenset[str] = frozenset(
    {"embodiments", "num_demos", "out", "workers", "overwrite"}
)

# Settings added after datasets were first written, with the value that means "off"
# (what those datasets did): left out of their settings and sweep IDs at that value, so
# those datasets keep matching (and are extended) as before.
ADDED_OFF_VALUES: dict[str, Any] = {"after_solved": 0}


class CollectConfig(XirlConfig):
    """One ``xirl collect`` run. Demo ``i`` of an embodiment depends only on the generator
    settings (``generator_settings``), the embodiment and ``i``; never on ``workers``."""

    embodiments: EmbodimentList = Field(
        default_factory=lambda: list(EMBODIMENTS),
        description=f"Embodiments to collect, comma-separated ({', '.join(EMBODIMENTS)}).",
    )
    num_demos: int = Field(
        1000, ge=1, description="Demos per embodiment (train and valid together)."
    )
    valid_fraction: float = Field(
        0.1, ge=0.0, lt=1.0, description="Share of each embodiment's demos put in valid/."
    )
    out: Path = Field(Path("data/xmagical"), description="Dataset folder to write.")
    seed: Seed = Field(0, description="Base seed; fixes every scene, expert and split.")
    image_size: ImageSize = Field(384, description="Side of the square frames, in pixels.")
    view: View = Field("allo", description="Camera: allo (whole arena) or ego (follows the agent).")
    variant: VariantName = Field(
        "TestLayout", description="X-MAGICAL task variant (Demo, TestLayout, TestShape, ...)."
    )
    policy: PolicyName = Field(
        "scripted",
        description=f"{POLICY_NAMES.spoken()}.",
    )
    noise: float = Field(
        0.1,
        ge=0.0,
        le=1.0,
        description="Expert action noise level; 0 = deterministic expert (not used by "
        "checkpoint policies).",
    )
    max_steps: int = Field(
        300, ge=1, description="Step cap of one episode while collecting (the task never ends)."
    )
    after_solved: int = Field(
        0,
        ge=0,
        le=1000,
        description="Steps recorded after the task is done, the robot stepping back from "
        "the goal to a random spot (a number up to this, drawn per demo); 0: a demo ends "
        "when the last block is in.",
    )
    max_attempts: int = Field(
        20,
        ge=1,
        description="Episodes tried per demo before giving it up (scripted and checkpoint "
        "policies).",
    )
    format: VideoFormat = Field(
        "png", description="png (a folder of frames per demo) or mp4 (one video file per demo)."
    )
    workers: int = Field(1, ge=1, le=256, description="Worker processes (1 = in this process).")
    overwrite: bool = Field(
        False, description="Delete an existing dataset in --out first, whatever its settings."
    )

    @model_validator(mode="before")
    @classmethod
    def _checkpoint_embodiment_default(cls, data: Any) -> Any:
        """A checkpoint policy collects its run's embodiment unless told otherwise."""
        if isinstance(data, dict) and "embodiments" not in data:
            if is_checkpoint_policy(data.get("policy")):
                try:
                    emb = locate_policy_checkpoint(data["policy"]).embodiment
                except ValueError:
                    return data  # the policy field reports it
                data = {**data, "embodiments": [emb]}
        return data

    @field_validator("policy")
    @classmethod
    def _checkpoint_fits_embodiments(cls, value: str, info: ValidationInfo) -> str:
        embodiments = info.data.get("embodiments")  # absent when they were invalid
        if not is_checkpoint_policy(value) or embodiments is None:
            return value
        ckpt = locate_policy_checkpoint(value)
        if list(embodiments) != [ckpt.embodiment]:
            raise ValueError(
                f"RL run {ckpt.run_dir} is a {ckpt.embodiment} policy: it can collect "
                f"{ckpt.embodiment} only, not {','.join(embodiments)} "
                f"(set embodiments to {ckpt.embodiment} or leave them out)"
            )
        return value

    def fingerprint(self, resumable: frozenset[str] = frozenset()) -> dict[str, Any]:
        """Flattened settings, ``ADDED_OFF_VALUES`` left out where they are off."""
        return {
            k: v
            for k, v in super().fingerprint(resumable).items()
            if not (k in ADDED_OFF_VALUES and v == ADDED_OFF_VALUES[k])
        }

    def generator_settings(self) -> dict[str, Any]:
        """The settings a dataset folder must keep for its demos to stay comparable; with
        a checkpoint policy also ``policy_sha256``, the checkpoint file's digest, so
        demos of a retrained policy are not mixed into the same folder; and the env's
        ``physics`` version, so demos of an earlier physics model are not either."""
        settings = {k: v for k, v in self.to_dict().items() if k not in RUN_ONLY_FIELDS}
        for key, off in ADDED_OFF_VALUES.items():  # datasets made before the setting existed
            if settings.get(key) == off:
                del settings[key]
        settings["physics"] = PHYSICS_VERSION
        if is_checkpoint_policy(self.policy):
            settings["policy_sha256"] = locate_policy_checkpoint(self.policy).digest()
        return settings
