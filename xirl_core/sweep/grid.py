"""A grid file: the axes of an experiment and the stages each cell of it runs.

    name: paper-cross                 # optional; the file's stem by default
    setting: cross                    # cross: encoder on the other bodies; same: on the body
    axes:
      algorithms: [tcc, env]          # representation algorithms, or built-in rewards (env)
      embodiments: [longstick]        # the bodies RL trains (held out, in the cross setting)
      seeds: [0, 1, 2]                # RL seeds
      presets: [cpu]                  # paper, cpu or cpu-small, for pretrain and train-rl
      variants:                       # optional: named extra --set overrides per stage
        lr3e-4: {train-rl: [sac.lr=3e-4]}
    stages:                           # which stages run; each takes set: and resources:
      collect: {set: [num_demos=150, image_size=64]}
      pretrain: {set: [train.max_iters=4000], resources: {cpus: 1, gpus: 1}}
      embed-goal: {}
      eval-alignment: {set: [rollouts=0]}
      train-rl: {set: [steps=100000]}
    data: data/xmagical               # instead of stages.collect: an existing dataset

Each ``set`` entry is a ``--set key=value`` of that stage's settings model
(``CollectConfig``, ``PretrainConfig``, ``EmbedGoalSettings``, ``AlignmentSettings``,
``RLConfig``), checked key by key when the plan is made, before anything runs.
``load_grid`` turns every mistake (an unknown key, algorithm or embodiment, a stage
whose input stage is missing) into one ``XirlError`` line naming the key.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

from pydantic import (
    BaseModel,
    BeforeValidator,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from xirl_core.config.algorithms import ALGORITHM_SETTINGS
from xirl_core.config.base import XirlConfig
from xirl_core.config.fields import DISTANCE_NAMES, EmbodimentName, Seed, Split
from xirl_core.config.layers import read_yaml_layer
from xirl_core.config.pretrain import PRETRAIN_PRESETS, PresetName
from xirl_core.config.rl import BUILT_IN_REWARDS
from xirl_core.errors import XirlError
from xirl_core.registry import UnknownNameError, spoken_list, unknown_name_message

# The pipeline, in order; a stage needs the one named beside it (NEEDS).
STAGE_NAMES: tuple[str, ...] = ("collect", "pretrain", "embed-goal", "eval-alignment", "train-rl")
StageName = Literal["collect", "pretrain", "embed-goal", "eval-alignment", "train-rl"]
NEEDS: dict[str, str | None] = {
    "collect": None,
    "pretrain": "collect",  # or the grid's data:
    "embed-goal": "pretrain",
    "eval-alignment": "embed-goal",
    "train-rl": "embed-goal",  # only for learned rewards
}
VARIANT_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")


def builtin_rewards() -> tuple[str, ...]:
    return BUILT_IN_REWARDS


def _algorithm(value: Any) -> str:
    """An algorithm of ``xirl_core.algos.ALGORITHMS`` by its own name (xirl -> tcc), or a
    built-in reward (env, debris_height), which trains no encoder."""
    name = value.strip().lower() if isinstance(value, str) else value
    if name in builtin_rewards():
        return name
    if name in ALGORITHM_SETTINGS:
        return ALGORITHM_SETTINGS.canonical(name)
    raise UnknownNameError(
        unknown_name_message("algorithm", value, [*ALGORITHM_SETTINGS, *builtin_rewards()])
    )


def _distinct(values: list[Any]) -> list[Any]:
    return list(dict.fromkeys(values))


AlgorithmName = Annotated[str, BeforeValidator(_algorithm)]


def is_learned(algorithm: str) -> bool:
    """Whether an algorithm-axis entry has a learned reward (needs a pretraining)."""
    return algorithm not in builtin_rewards()


# -- the settings of the two stages whose commands take plain flags -------------------
def _distance(value: Any) -> Any:
    return value if value is None else DISTANCE_NAMES.canonical(value)


class EmbedGoalSettings(XirlConfig):
    """``xirl embed-goal``'s options, as a sweep's embed-goal cells take them."""

    distance: Annotated[str | None, BeforeValidator(_distance)] = Field(
        None,
        description=f"{DISTANCE_NAMES.spoken()}, for "
        "distance-to-goal rewards only (default: the reward's own, l2; a goal classifier "
        "takes none).",
    )
    device: Literal["auto", "cpu", "cuda"] = Field("cpu", description="auto, cpu or cuda.")


class AlignmentSettings(XirlConfig):
    """``xirl eval-alignment``'s options, as a sweep's eval-alignment cells take them."""

    split: Split = Field("valid", description="train or valid.")
    max_videos: int = Field(20, ge=2, description="Videos per embodiment (reference: 20).")
    rollouts: int = Field(
        20, ge=0, description="Noisy-expert rollouts per embodiment for the reward figure."
    )
    device: Literal["auto", "cpu", "cuda"] = Field("cpu", description="auto, cpu or cuda.")
    scenes: bool = Field(
        False, description="Also the hand-placed scene check and its finish margin per body."
    )


# -- the grid file ---------------------------------------------------------------------
class Resources(XirlConfig):
    """What one cell of a stage asks: of a Ray cluster, CPUs and GPUs; of the local
    backend, ``cpus`` of its ``--jobs`` slots (rounded up, at least 1)."""

    cpus: float = Field(1.0, ge=0.0, description="CPUs a cell reserves.")
    gpus: float = Field(0.0, ge=0.0, description="GPUs a cell reserves (fractions share one).")


class StageSpec(XirlConfig):
    """One stage of the grid: its ``--set`` overrides and its resources."""

    set: list[str] = Field(default_factory=list, description="key=value overrides.")
    resources: Resources = Field(default_factory=Resources, description="Per-cell resources.")


class Stages(XirlConfig):
    """The stages that run; a stage left out runs no cell."""

    collect: StageSpec | None = None
    pretrain: StageSpec | None = None
    embed_goal: StageSpec | None = Field(None, alias="embed-goal")
    eval_alignment: StageSpec | None = Field(None, alias="eval-alignment")
    train_rl: StageSpec | None = Field(None, alias="train-rl")

    @model_validator(mode="before")
    @classmethod
    def _empty_means_defaults(cls, data: Any) -> Any:
        """``embed-goal:`` with nothing after it is a stage with default settings."""
        if isinstance(data, dict):
            return {k: ({} if v is None else v) for k, v in data.items()}
        return data

    def get(self, stage: str) -> StageSpec | None:
        return getattr(self, stage.replace("-", "_"))

    def names(self) -> list[str]:
        return [s for s in STAGE_NAMES if self.get(s) is not None]


class Axes(XirlConfig):
    """What varies from cell to cell; the plan is their product."""

    algorithms: list[AlgorithmName] = Field(min_length=1, description="Rewards RL compares.")
    embodiments: list[EmbodimentName] = Field(
        min_length=1, description="Bodies RL trains (held out from pretraining when cross)."
    )
    seeds: list[Seed] = Field(default_factory=lambda: [0], min_length=1, description="RL seeds.")
    presets: list[PresetName] = Field(
        min_length=1, description=f"{spoken_list(PRETRAIN_PRESETS.names())}."
    )
    variants: dict[str, dict[StageName, list[str]]] = Field(
        default_factory=dict, description="Named extra --set overrides per stage."
    )

    @field_validator("algorithms", "embodiments", "seeds", "presets")
    @classmethod
    def _distinct_values(cls, values: list[Any]) -> list[Any]:
        """A value listed twice (or tcc beside its alias xirl) is one cell, not two."""
        return _distinct(values)

    @field_validator("variants")
    @classmethod
    def _variant_names(cls, variants: dict[str, Any]) -> dict[str, Any]:
        for name in variants:
            if not VARIANT_NAME.fullmatch(name):
                raise ValueError(f"variant name {name!r}: use letters, digits and _ . + - only")
        return variants


class Grid(XirlConfig):
    """One grid file."""

    name: str | None = Field(None, description="The grid's name (default: the file's stem).")
    setting: Literal["cross", "same"] = Field(
        description="cross: the encoder is trained on the other bodies; same: on the body."
    )
    data: Path | None = Field(None, description="An existing dataset, instead of collect.")
    axes: Axes
    stages: Stages

    @model_validator(mode="after")
    def _stages_have_their_inputs(self) -> Grid:
        present = self.stages.names()
        if not present:
            raise ValueError(f"stages: name at least one of {', '.join(STAGE_NAMES)}")
        if self.stages.collect is not None and self.data is not None:
            raise ValueError("data: give stages.collect or data (an existing dataset), not both")
        learned = [a for a in self.axes.algorithms if is_learned(a)]
        for stage in present:
            need = NEEDS[stage]
            if stage == "pretrain" and self.stages.collect is None and self.data is None:
                raise ValueError(
                    "stages.pretrain needs its dataset: add stages.collect, or data: (the "
                    "folder of an existing dataset)"
                )
            if stage == "train-rl" and not learned:
                continue  # built-in rewards only: no encoder needed
            if stage != "pretrain" and need is not None and self.stages.get(need) is None:
                why = f" (learned rewards: {', '.join(learned)})" if stage == "train-rl" else ""
                raise ValueError(f"stages.{stage} needs stages.{need}{why}")
        for variant, sets in self.axes.variants.items():
            for stage in sets:
                if self.stages.get(stage) is None:
                    raise ValueError(
                        f"axes.variants.{variant}.{stage}: the grid has no stages.{stage}"
                    )
        return self

    def stage_sets(self, stage: str, variant: str | None) -> list[str]:
        """The stage's ``set`` entries, then the variant's for that stage."""
        spec = self.stages.get(stage)
        own = list(spec.set) if spec is not None else []
        extra = self.axes.variants.get(variant, {}).get(stage, []) if variant else []
        return own + list(extra)

    def resources(self, stage: str) -> Resources:
        spec = self.stages.get(stage)
        return spec.resources if spec is not None else Resources()

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json", by_alias=True, exclude_none=True)


def load_grid(path: Path) -> Grid:
    """The grid of a YAML file; an XirlError of one line for any mistake in it."""
    path = Path(path)
    data = read_yaml_layer(path, "grid")
    try:
        grid = Grid.model_validate(data)
    except ValidationError as exc:
        raise XirlError(f"grid {path}: {describe_grid_error(exc)}") from None
    if grid.name is None:
        grid = grid.model_copy(update={"name": path.stem})
    return grid


def describe_grid_error(exc: ValidationError) -> str:
    """Each problem as ``key: what is wrong``, the key dotted as in the file."""
    parts = []
    for err in exc.errors(include_url=False):
        loc = tuple(err.get("loc", ()))
        key = _dotted(loc)
        msg = str(err["msg"]).removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            keys = _keys_at(Grid, loc[:-1])
            hint = f"; keys at {_dotted(loc[:-1]) or 'the top level'}: {keys}" if keys else ""
            parts.append(f"unknown key {key!r}{hint}")
        elif err["type"] == "missing":
            parts.append(f"{key} is required")
        elif not loc:
            parts.append(msg)
        else:
            parts.append(f"{key}: {msg} (got {err.get('input')!r})")
    return "; ".join(parts)


def _dotted(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _keys_at(model: type[BaseModel], loc: tuple[Any, ...]) -> str:
    """The keys the model allows at ``loc`` (by their names in the file), or ''."""
    current: Any = model
    for part in loc:
        if not (isinstance(current, type) and issubclass(current, BaseModel)):
            return ""
        field = next((f for n, f in current.model_fields.items() if (f.alias or n) == part), None)
        if field is None:
            return ""
        current = next(
            (
                a
                for a in (field.annotation, *get_args(field.annotation))
                if isinstance(a, type) and issubclass(a, BaseModel)
            ),
            None,
        )
    if isinstance(current, type) and issubclass(current, BaseModel):
        return ", ".join(f.alias or n for n, f in current.model_fields.items())
    return ""
