"""From a grid to its cells: resolved configs, stable IDs, folders, dependencies, status.

The configs are built the way the commands build them, with the same layer functions:
``CollectConfig`` from the collect stage's ``set``; ``pretrain_preset(preset, algo)``
then the data flags (``--data``, ``--holdout`` or ``--embodiments``) then ``set`` for
``PretrainConfig``; ``rl_preset_layer(preset, embodiment)`` then ``reward_layer`` and
``--seed`` then ``set`` for ``RLConfig`` (``resolve_layers``, validated as a whole).
An algorithm's own needs come after the grid's ``set`` (meant for all algorithms of the
stage): its ``AlgorithmSettings.required_model`` settings, and for one that trains
nothing (``AlgorithmSettings.trains`` False: ImageNet features) 0 iterations, a
pretraining cell whose run folder holds the encoder the reward uses.

The sweep folder (``out``):

    sweep.json                       the plan: the grid and every cell (the report reads it)
    data/xmagical-{id8}/             collect
    pretrain/{algo}-holdout-{emb}-{id8}/   pretrain (+ goal.npy, reward.json: embed-goal)
             {algo}-same-{emb}-{id8}/      (setting: same)
    alignment/{algo}-holdout-{emb}-{id8}.json   eval-alignment
    rl/{algo}-{emb}-s{seed}-{id8}/   train-rl
    logs/{stage}/{name}-{id8}.log    each cell's output
    cells/{id}.json                  done records

where id8 is the first 8 hex digits of the cell's ID (``ids``). A cell is ``done``
when its done record and its output exist and every cell it depends on is done;
``partial`` when it left something to resume from; else ``todo``.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from fnmatch import fnmatchcase
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from xirl_core.config.algorithms import ALGORITHM_SETTINGS
from xirl_core.config.base import XirlConfig
from xirl_core.config.collect import CollectConfig, is_checkpoint_policy
from xirl_core.config.layers import resolve_layers
from xirl_core.config.pretrain import PretrainConfig, pretrain_preset
from xirl_core.config.rl import RLConfig, rl_preset_layer
from xirl_core.errors import XirlError
from xirl_core.io import atomic_write_json
from xirl_core.run_names import pretrain_run_name, rl_run_name
from xirl_core.sweep.cells import STAGES, read_record
from xirl_core.sweep.grid import (
    STAGE_NAMES,
    AlignmentSettings,
    EmbedGoalSettings,
    Grid,
    is_learned,
)
from xirl_core.sweep.ids import SHORT, cell_id, identity
from xmagical import PHYSICS_VERSION

PLAN_FILE = "sweep.json"
PLAN_FORMAT = 1


@dataclass(frozen=True)
class Cell:
    """One unit of work: a stage run on one resolved config."""

    id: str
    stage: str
    name: str  # what the run is called outside sweeps (tcc-holdout-gripper, tcc-gripper-s0)
    path: str  # its output, relative to the sweep folder
    config: dict[str, Any]  # the resolved settings it runs
    deps: tuple[str, ...] = ()  # IDs of the cells it needs
    axes: dict[str, Any] = field(default_factory=dict)  # where it sits in the grid
    trains: bool = True  # False: a pretraining cell of an algorithm that trains nothing
    input: str | None = None  # the output of its dependency it reads (relative), if any
    what: str = ""  # one line for people
    also: tuple[dict[str, Any], ...] = ()  # other places in the grid that plan this same cell

    @property
    def short(self) -> str:
        return self.id[:SHORT]

    @property
    def label(self) -> str:
        return f"{self.name}-{self.short}"

    @property
    def log(self) -> str:
        return f"logs/{self.stage}/{self.label}.log"

    @property
    def record(self) -> str:
        return f"cells/{self.id}.json"

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "stage": self.stage,
            "name": self.name,
            "path": self.path,
            "input": self.input,
            "log": self.log,
            "deps": list(self.deps),
            "axes": self.axes,
            "trains": self.trains,
            "what": self.what,
            "also": list(self.also),
            "config": self.config,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Cell:
        return cls(
            id=data["id"],
            stage=data["stage"],
            name=data["name"],
            path=data["path"],
            config=data["config"],
            deps=tuple(data.get("deps", ())),
            axes=data.get("axes", {}),
            trains=data.get("trains", True),
            input=data.get("input"),
            what=data.get("what", ""),
            also=tuple(data.get("also", ())),
        )


@dataclass
class Plan:
    """The cells of a grid, in an order where every cell comes after its dependencies."""

    grid: Grid | dict[str, Any]
    out: Path
    cells: list[Cell]

    def __post_init__(self) -> None:
        self.by_id = {c.id: c for c in self.cells}

    def __iter__(self) -> Iterator[Cell]:
        return iter(self.cells)

    def of_stage(self, stage: str) -> list[Cell]:
        return [c for c in self.cells if c.stage == stage]

    def select(self, patterns: Sequence[str]) -> Plan:
        """The cells whose name or label matches one of the shell-style ``patterns``
        (``tcn-*``, ``*-longstick-s0``), and every cell they need: a slice of the grid
        to run now (another machine, a later session) with the same IDs and folders.
        A pattern that matches no cell is an XirlError naming it."""
        keep: set[str] = set()
        for pattern in patterns:
            hits = [c for c in self.cells if fnmatchcase(c.name, pattern)
                    or fnmatchcase(c.label, pattern)]  # fmt: skip
            if not hits:
                example = next((c.name for c in self.cells if c.stage == "train-rl"), "")
                hint = f" (cell names look like {example!r})" if example else ""
                raise XirlError(f"--only {pattern!r} matches no cell of the grid{hint}")
            todo = [c.id for c in hits]
            while todo:
                cell_id = todo.pop()
                if cell_id not in keep:
                    keep.add(cell_id)
                    todo.extend(self.by_id[cell_id].deps)
        return Plan(self.grid, self.out, [c for c in self.cells if c.id in keep])

    def abs(self, relative: str) -> Path:
        return self.out / relative

    def status(self) -> dict[str, str]:
        """ID -> done, partial or todo (see the module docstring)."""
        out: dict[str, str] = {}
        for cell in self.cells:  # dependencies first
            stage = STAGES[cell.stage]
            path = self.abs(cell.path)
            record = read_record(self.abs(cell.record))
            done = (
                record is not None
                and record.get("status") == "done"
                and stage.complete(path)
                and all(out.get(d) == "done" for d in cell.deps)
            )
            out[cell.id] = "done" if done else ("partial" if stage.started(path) else "todo")
        return out

    def task(self, cell: Cell) -> dict[str, Any]:
        """What ``execute_cell`` needs to run ``cell``: plain values, absolute paths."""
        return {
            "id": cell.id,
            "stage": cell.stage,
            "name": cell.label,
            "path": str(self.abs(cell.path)),
            "input": str(self.abs(cell.input)) if cell.input else None,
            "log": str(self.abs(cell.log)),
            "record": str(self.abs(cell.record)),
            "config": cell.config,
        }

    def to_dict(self) -> dict[str, Any]:
        grid = self.grid.to_dict() if isinstance(self.grid, Grid) else self.grid
        return {
            "format": PLAN_FORMAT,
            "grid": grid,
            "written_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "cells": [c.to_dict() for c in self.cells],
        }


def write_plan(plan: Plan) -> Path:
    """``sweep.json`` in the sweep folder (atomically), which ``read_plan`` loads."""
    path = plan.out / PLAN_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(path, plan.to_dict())
    return path


def read_plan(sweep_dir: Path) -> Plan:
    """The plan a sweep wrote; an XirlError if ``sweep_dir`` holds none."""
    path = Path(sweep_dir) / PLAN_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise XirlError(f"not a sweep folder (no {PLAN_FILE}): {sweep_dir}") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise XirlError(f"unreadable {path}: {exc}") from exc
    if data.get("format") != PLAN_FORMAT:
        raise XirlError(f"{path} has format {data.get('format')!r}; expected {PLAN_FORMAT}")
    return Plan(data["grid"], Path(sweep_dir), [Cell.from_dict(c) for c in data["cells"]])


# -- building ----------------------------------------------------------------------------
def build_plan(grid: Grid, out: Path) -> Plan:
    """Every cell of ``grid`` with its sweep folder ``out``; XirlError (naming the grid key)
    for settings that do not validate. Nothing is written."""
    builder = _Builder(grid, Path(out).resolve())
    return Plan(grid, builder.out, builder.build())


class _Builder:
    def __init__(self, grid: Grid, out: Path) -> None:
        self.grid, self.out = grid, out
        self.cells: dict[str, Cell] = {}
        self.variants: list[str | None] = list(grid.axes.variants) or [None]

    def build(self) -> list[Cell]:
        for preset in self.grid.axes.presets:
            for variant in self.variants:
                # A variant may change the demos too (collect's set): its own dataset cell,
                # one cell when the settings are the same.
                has_collect = self.grid.stages.collect is not None
                collect = self._collect(variant) if has_collect else None
                for emb in self.grid.axes.embodiments:
                    for algo in self.grid.axes.algorithms:
                        self._chain(collect, preset, variant, emb, algo)
        order = {s: i for i, s in enumerate(STAGE_NAMES)}
        return sorted(self.cells.values(), key=lambda c: order[c.stage])  # stable sort

    def _add(self, cell: Cell) -> Cell:
        """Register ``cell``; a cell already planned under the same ID is the same cell."""
        known = self.cells.get(cell.id)
        if known is not None:  # e.g. an env-reward run that two variants of pretraining share
            if cell.axes != known.axes and cell.axes not in known.also:
                known = dataclasses.replace(known, also=(*known.also, cell.axes))
                self.cells[cell.id] = known
            return known
        clash = next((c for c in self.cells.values() if c.short == cell.short), None)
        if clash is not None:  # pragma: no cover (1 in 4e9 per pair)
            raise XirlError(f"cell IDs {clash.id} and {cell.id} share their first {SHORT} digits")
        self.cells[cell.id] = cell
        return cell

    def _resolve(
        self,
        stage: str,
        model: type[XirlConfig],
        layers: list[dict[str, Any]],
        variant: str | None,
        last: tuple[str, ...] = (),
    ) -> Any:
        """The stage's config from ``layers``, the grid's and the variant's ``set``, then
        ``last``; an XirlError naming the grid key for anything that does not validate."""
        sets = [*self.grid.stage_sets(stage, variant), *last]
        try:
            return resolve_layers(model, *layers, sets=sets)
        except XirlError as exc:
            raise XirlError(f"grid stages.{stage}.set: {exc}") from None
        except ValidationError as exc:
            raise XirlError(f"grid stages.{stage}: {_describe(exc)}") from None

    def _collect(self, variant: str | None) -> Cell:
        config = self._resolve("collect", CollectConfig, [], variant)
        assert isinstance(config, CollectConfig)
        if is_checkpoint_policy(config.policy):  # its checkpoint, found once, here
            from xirl_core.data.collect import resolve_policy

            try:
                config, _ = resolve_policy(config)
            except XirlError as exc:
                given = config.policy
                raise XirlError(f"grid stages.collect: invalid policy {given!r}: {exc}") from None
        missing = [e for e in self.grid.axes.embodiments if e not in config.embodiments]
        if missing:
            raise XirlError(
                f"grid axes.embodiments: {', '.join(missing)} not collected (stages.collect "
                f"embodiments: {', '.join(config.embodiments)})"
            )
        if self.grid.setting == "cross" and len(config.embodiments) < 2:
            raise XirlError(
                "grid stages.collect: the cross setting needs at least two embodiments "
                f"(collected: {', '.join(config.embodiments)})"
            )
        # The physics version joins the ID: a dataset of another physics is another cell.
        settings = {**identity("collect", config, has_deps=False), "physics": PHYSICS_VERSION}
        id_ = cell_id("collect", settings, [])
        path = f"data/xmagical-{id_[:SHORT]}"
        config = config.model_copy(update={"out": self.out / path})
        shown = f"{', '.join(config.embodiments)} x {config.num_demos} demos"
        what = f"{shown}, {config.image_size} px, {config.policy} policy"
        return self._add(Cell(id_, "collect", "xmagical", path, config.to_dict(), what=what))

    def _chain(
        self, collect: Cell | None, preset: str, variant: str | None, emb: str, algo: str
    ) -> None:
        """The cells of one algorithm on one embodiment: encoder, reward, alignment, RL."""
        stages = self.grid.stages
        goal: Cell | None = None
        axes: dict[str, Any] = {"algorithm": algo, "embodiment": emb, "preset": preset}
        if variant is not None:
            axes["variant"] = variant
        if is_learned(algo) and stages.pretrain is not None:
            encoder = self._pretrain(collect, variant, axes)
            if stages.embed_goal is not None:
                goal = self._embed_goal(encoder, variant)
                if stages.eval_alignment is not None:
                    self._eval_alignment(goal, encoder, variant)
        if stages.train_rl is not None and (goal is not None or not is_learned(algo)):
            for seed in self.grid.axes.seeds:
                self._train_rl(goal, variant, {**axes, "seed": seed})

    def _pretrain(self, collect: Cell | None, variant: str | None, axes: dict[str, Any]) -> Cell:
        algo, emb, preset = axes["algorithm"], axes["embodiment"], axes["preset"]
        root = str(self.out / collect.path) if collect is not None else _data_root(self.grid)
        data: dict[str, Any] = {"root": root}
        if self.grid.setting == "cross":
            data["holdout"] = emb
        else:
            data["embodiments"] = [emb]
        layers = [pretrain_preset(preset, algo), {"data": data}]
        algorithm = ALGORITHM_SETTINGS[algo]
        trains = algorithm.trains
        # What the algorithm cannot do without wins over the grid's stage-wide set (meant
        # for the other algorithms): its model settings (a 1-logit head...), and 0
        # iterations when it trains nothing (the encoder as initialised: a folder for the
        # reward). JSON is YAML, as --set parses values.
        last = tuple(f"model.{k}={json.dumps(v)}" for k, v in algorithm.required_model.items())
        last += () if trains else ("train.max_iters=0",)
        config = self._resolve("pretrain", PretrainConfig, layers, variant, last)
        deps = [collect.id] if collect is not None else []
        id_ = cell_id("pretrain", identity("pretrain", config, has_deps=bool(deps)), deps)
        name = pretrain_run_name(config.algo, config.data.holdout, config.data.embodiments)
        on = f"held-out {emb}" if self.grid.setting == "cross" else f"on {emb}"
        done = f"{config.train.max_iters} iterations" if trains else "not trained"
        what = f"{algo} encoder, {on}, {done}, preset {preset}{_variant_text(variant)}"
        cell = Cell(
            id_, "pretrain", name, f"pretrain/{name}-{id_[:SHORT]}", config.to_dict(),
            tuple(deps), dict(axes), trains, what=what,
        )  # fmt: skip
        return self._add(cell)

    def _embed_goal(self, encoder: Cell, variant: str | None) -> Cell:
        settings = self._resolve("embed-goal", EmbedGoalSettings, [], variant)
        deps = [encoder.id]
        id_ = cell_id("embed-goal", identity("embed-goal", settings, True), deps)
        shown = f" ({settings.distance} distance)" if settings.distance else ""
        what = f"reward files of {encoder.name}{shown}"
        cell = Cell(
            id_, "embed-goal", encoder.name, encoder.path, settings.to_dict(), tuple(deps),
            encoder.axes, input=encoder.path, what=what,
        )  # fmt: skip
        return self._add(cell)

    def _eval_alignment(self, goal: Cell, encoder: Cell, variant: str | None) -> Cell:
        settings = self._resolve("eval-alignment", AlignmentSettings, [], variant)
        deps = [goal.id]
        id_ = cell_id("eval-alignment", identity("eval-alignment", settings, True), deps)
        path = f"alignment/{encoder.name}-{id_[:SHORT]}.json"
        what = f"alignment of {encoder.name} ({settings.split}, {settings.max_videos} videos)"
        cell = Cell(
            id_, "eval-alignment", encoder.name, path, settings.to_dict(), tuple(deps),
            encoder.axes, input=encoder.path, what=what,
        )  # fmt: skip
        return self._add(cell)

    def _train_rl(self, goal: Cell | None, variant: str | None, axes: dict[str, Any]) -> Cell:
        from xirl_core.rl.reward_choice import reward_layer

        algo, emb, preset, seed = (axes[k] for k in ("algorithm", "embodiment", "preset", "seed"))
        pretrained = self.out / goal.path if goal is not None else None
        try:
            reward = reward_layer(algo, emb, pretrained, check_run=False)
        except XirlError as exc:
            raise XirlError(f"grid axes.algorithms: {exc}") from None
        layers = [rl_preset_layer(preset, emb), {**reward, "seed": seed}]
        config = self._resolve("train-rl", RLConfig, layers, variant)
        deps = [goal.id] if goal is not None else []
        id_ = cell_id("train-rl", identity("train-rl", config, bool(deps)), deps)
        name = rl_run_name(algo, emb, seed)
        what = (
            f"SAC on {emb}, reward {algo}, seed {seed}, {config.steps} steps, preset {preset}"
            f"{_variant_text(variant)}"
        )
        cell = Cell(
            id_, "train-rl", name, f"rl/{name}-{id_[:SHORT]}", config.to_dict(), tuple(deps),
            axes, what=what,
        )  # fmt: skip
        return self._add(cell)


def _data_root(grid: Grid) -> str:
    assert grid.data is not None  # the grid's validator requires collect or data
    return str(Path(grid.data).resolve())


def _variant_text(variant: str | None) -> str:
    return f", variant {variant}" if variant else ""


def _describe(exc: ValidationError) -> str:
    parts = []
    for err in exc.errors(include_url=False):
        key = ".".join(str(p) for p in err.get("loc", ())) or "settings"
        msg = str(err["msg"]).removeprefix("Value error, ")
        parts.append(f"invalid {key} {err.get('input')!r}: {msg}")
    return "; ".join(parts)
