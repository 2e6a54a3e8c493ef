"""Settings of ``xirl collect``: which demos to generate, how, and where to write them.

``policy`` is a name of ``xmagical.experts.POLICIES`` or ``checkpoint:PATH``, a trained
SAC policy (``xirl_core.rl.checkpoint_policy``). Validation reads no file: a checkpoint
policy is checked here only for its form. The command's up-front check
(``xirl_core.data.collect.resolve_policy``, once) finds the RL run and its checkpoint,
stores the policy as ``checkpoint:`` + the absolute path of the checkpoint file, makes
the run's embodiment the default of ``embodiments`` (a checkpoint collects its run's
embodiment only) and refuses other embodiments.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BeforeValidator, Field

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

CHECKPOINT_PREFIX = "checkpoint:"  # see xirl_core.rl.checkpoint_policy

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


def _policy(value: Any) -> str:
    if is_checkpoint_policy(value):
        if not value.strip()[len(CHECKPOINT_PREFIX) :].strip():
            raise ValueError(f"{CHECKPOINT_PREFIX}PATH needs a path (an RL run folder)")
        return value.strip()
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

    added_off_values: ClassVar[Mapping[str, Any]] = ADDED_OFF_VALUES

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

    def generator_settings(self, policy_sha256: str | None = None) -> dict[str, Any]:
        """The settings a dataset folder must keep for its demos to stay comparable; with
        a checkpoint policy also ``policy_sha256``, the checkpoint file's digest (the
        caller's, who read the file: a config reads none), so demos of a retrained
        policy are not mixed into the same folder; and the env's ``physics`` version, so
        demos of an earlier physics model are not either."""
        settings = self.fingerprint(RUN_ONLY_FIELDS)  # the fields are flat: no dotted keys
        settings["physics"] = PHYSICS_VERSION
        if is_checkpoint_policy(self.policy):
            if policy_sha256 is None:
                raise ValueError(f"the settings of policy {self.policy} need its policy_sha256")
            settings["policy_sha256"] = policy_sha256
        return settings
