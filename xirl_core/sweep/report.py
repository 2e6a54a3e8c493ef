"""``xirl report``: a sweep's learning curves and results table, as the paper shows them.

From the sweep's plan (``sweep.json``) and its RL runs' ``metrics.jsonl``
(``eval/success`` against ``step``):

- ``curves.png`` / ``curves.pdf``: one panel per embodiment (held out, in the cross
  setting), one line per algorithm: the mean over seeds with a band of their standard
  deviation, up to the last evaluation all its seeds have reached;
- ``per_seed.md`` / ``per_seed.csv``: every RL run's own success, the spread the
  band summarises: in Markdown one row per run at (at most) ten of its panel's
  evaluation steps, the last included; in CSV every evaluation, one line each;
- ``results.md`` / ``results.csv``: per embodiment and algorithm, the seeds with
  results, the final success and eval return (mean and std over seeds at that last
  common evaluation; the return is the env's own reward summed over an episode, the
  figure published curves of this benchmark are read in), the first step at which the
  mean success reaches 50% and 80% ("not reached" otherwise), and the encoder's
  Kendall's tau: in the cross setting the held-out body's videos against the other
  bodies' (``kendall_tau`` of ``cross`` in the eval-alignment cell's JSON, else the
  finished pretraining's last ``valid/tau_cross/{emb}``), in the same setting among the
  body's own videos (``within``, else ``valid/tau/{emb}``). A pretraining still running
  has no tau in the table: its last validation is not the encoder the RL runs will use.

- ``encoders.md`` / ``encoders.csv``: every evaluated encoder (an eval-alignment cell):
  its Kendall's tau on the body it was not trained on (cross setting) and, when the
  cell ran the scene check (``scenes=true``), the finish margin on each body with the
  scenes that decide it (xirl_core.evaluation.scenes). A sweep of encoders only, with
  no RL stage, reports these tables alone.

A line is an algorithm, with its preset and variant when the grid has several. Runs
with no evaluation yet are left out (the table says how many seeds it averages), so a
report of a sweep still running shows what exists so far. Every file is renamed into
place complete.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xirl_core.errors import RunError, XirlError
from xirl_core.io import atomic_write_bytes
from xirl_core.run_folder import read_metrics
from xirl_core.sweep.cells import read_record
from xirl_core.sweep.plan import Cell, Plan, read_plan

THRESHOLDS: tuple[float, ...] = (0.5, 0.8)
NOT_REACHED = "not reached"
FIGURES = ("curves.png", "curves.pdf")
TABLES = ("results.md", "results.csv")
PER_SEED = ("per_seed.md", "per_seed.csv")
ENCODERS = ("encoders.md", "encoders.csv")
PER_SEED_COLUMNS = 10


@dataclass(frozen=True)
class Row:
    """One line of the table: an algorithm (label) on one embodiment."""

    embodiment: str
    label: str
    algorithm: str
    seeds: int  # with at least one evaluation
    planned: int
    final_step: int | None
    final_mean: float | None
    final_std: float | None
    final_return: tuple[float, float] | None  # mean, std
    steps_to: dict[float, int | None]
    kendall_tau: float | None


@dataclass(frozen=True)
class SeedRun:
    """One RL run's evaluations: a seed of a line of the table."""

    embodiment: str
    label: str
    algorithm: str
    seed: int
    points: list[tuple[int, float]]


def sweep_results(sweep_dir: Path) -> tuple[Plan, list[Row], dict[str, list[Any]]]:
    """The plan, the table's rows, and the curves per panel title."""
    from xirl_core.viz.learning_curves import first_step_reaching, seed_curve

    plan = read_plan(sweep_dir)
    grid = plan.grid if isinstance(plan.grid, dict) else plan.grid.to_dict()
    axes = grid.get("axes", {})
    setting = grid.get("setting", "cross")
    groups = _groups(plan, axes)
    rows: list[Row] = []
    panels: dict[str, list[Any]] = {}
    for (emb, label), (algo, cells) in groups.items():
        evaluated = [(c, p) for c in cells if (p := _eval_points(plan, c))]
        points = [p for _, p in evaluated]
        curve = seed_curve(label, points) if points else None
        final_mean = final_std = final_step = final_return = None
        steps_to: dict[float, int | None] = dict.fromkeys(THRESHOLDS)
        if curve is not None and len(curve.steps):
            last = curve.success[:, -1]
            final_step, final_mean, final_std = int(curve.steps[-1]), last.mean(), last.std()
            final_return = _returns_at(plan, [c for c, _ in evaluated], final_step)
            steps_to = {t: first_step_reaching(curve, t) for t in THRESHOLDS}
            title = f"held-out {emb}" if setting == "cross" else emb
            panels.setdefault(title, []).append(curve)
        rows.append(
            Row(
                emb, label, algo, len(points), len(cells), final_step,
                None if final_mean is None else float(final_mean),
                None if final_std is None else float(final_std),
                final_return, steps_to, _tau(plan, cells, emb, setting),
            )
        )  # fmt: skip
    return plan, rows, panels


def seed_runs(plan: Plan) -> list[SeedRun]:
    """Every RL run with an evaluation, in the table's order, then by seed."""
    axes = (plan.grid if isinstance(plan.grid, dict) else plan.grid.to_dict()).get("axes", {})
    runs = []
    for (emb, label), (algo, cells) in _groups(plan, axes).items():
        for cell in sorted(cells, key=lambda c: c.axes["seed"]):
            points = _eval_points(plan, cell)
            if points:
                runs.append(SeedRun(emb, label, algo, int(cell.axes["seed"]), points))
    return runs


def write_report(sweep_dir: Path, out_dir: Path) -> list[Path]:
    """Write the figures and tables of the sweep in ``sweep_dir`` into ``out_dir``."""
    from xirl_core.viz.learning_curves import plot_curve_panels

    plan, rows, panels = sweep_results(sweep_dir)
    encoders = encoder_rows(plan)
    if not panels and not encoders:
        raise RunError(
            f"no RL run of the sweep in {sweep_dir} has an evaluation yet, and no encoder "
            "has been evaluated (eval-alignment)"
        )
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise XirlError(f"cannot create {out_dir}: {exc}") from exc
    grid = plan.grid if isinstance(plan.grid, dict) else plan.grid.to_dict()
    name = grid.get("name") or Path(sweep_dir).name
    written: list[Path] = []
    if panels:
        figures = [out_dir / f for f in FIGURES]
        written += plot_curve_panels(panels, figures, title=figure_title(grid, name))
        md, csv_path = (out_dir / t for t in TABLES)
        atomic_write_bytes(md, markdown_table(rows, name, grid.get("setting", "cross")).encode())
        atomic_write_bytes(csv_path, csv_table(rows).encode())
        runs = seed_runs(plan)
        seed_md, seed_csv = (out_dir / t for t in PER_SEED)
        atomic_write_bytes(seed_md, per_seed_markdown(runs, name).encode())
        atomic_write_bytes(seed_csv, per_seed_csv(runs).encode())
        written += [md, csv_path, seed_md, seed_csv]
    if encoders:
        enc_md, enc_csv = (out_dir / t for t in ENCODERS)
        atomic_write_bytes(enc_md, encoders_markdown(encoders, name).encode())
        atomic_write_bytes(enc_csv, encoders_csv(encoders).encode())
        written += [enc_md, enc_csv]
    return written


@dataclass(frozen=True)
class EncoderRow:
    """One evaluated encoder: tau on its held-out body and the finish margin per body."""

    label: str
    holdout: str | None
    tau_cross: float | None
    margins: dict[str, float]
    deciding: dict[str, tuple[str, str]]  # body -> (worst finished, best unfinished) names
    optimum: float | None = None  # the held-out body's optimum margin (None: not reported)


def encoder_rows(plan: Plan) -> list[EncoderRow]:
    """Every eval-alignment cell whose JSON report exists, in the plan's order."""
    axes = (plan.grid if isinstance(plan.grid, dict) else plan.grid.to_dict()).get("axes", {})
    several_presets = len(axes.get("presets", [])) > 1
    out = []
    for cell in plan.of_stage("eval-alignment"):
        try:
            report = json.loads(plan.abs(cell.path).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        where = cell.axes
        label = where.get("algorithm", cell.name)
        if several_presets:
            label += f" ({where.get('preset')})"
        if where.get("variant"):
            label += f" [{where['variant']}]"
        holdout = report.get("holdout")
        entry = (report.get("embodiments") or {}).get(holdout) or {}
        tau = (entry.get("cross") or {}).get("kendall_tau")
        scenes = report.get("scenes") or {}
        optimum = _optimum_margin(scenes.get(holdout) or {})
        out.append(
            EncoderRow(
                label,
                holdout,
                None if tau is None else float(tau),
                {b: float(v["finish_margin"]) for b, v in scenes.items()},
                {
                    b: (v["worst_finished"]["name"], v["best_unfinished"]["name"])
                    for b, v in scenes.items()
                },
                None if optimum is None else float(optimum),
            )
        )
    return out


def _optimum_margin(entry: dict[str, Any]) -> float | None:
    """The optimum margin of one body's scene check; computed from its scenes' rewards
    for reports written before it was stored."""
    if "optimum_margin" in entry:
        return entry["optimum_margin"]
    scenes = entry.get("scenes") or []
    done = [s["reward"] for s in scenes if s.get("finished")]
    undone = [s["reward"] for s in scenes if not s.get("finished")]
    return max(done) - max(undone) if done and undone else None


def encoders_markdown(rows: Sequence[EncoderRow], name: str) -> str:
    bodies = list(dict.fromkeys(b for r in rows for b in r.margins))
    lines = [
        f"# {name}: encoders",
        "",
        "tau x: Kendall's tau of the held-out body's videos against the other bodies'. "
        "Finish margin: the reward of the worst finished scene minus that of the best "
        "unfinished one (positive: every finished scene is paid more than every unfinished "
        "one); the held-out body's in bold, with the scenes that decide it. Optimum: the "
        "held-out body's best finished scene minus its best unfinished one (positive: the "
        "highest-paid scene is a finished one).",
        "",
        "| encoder | held out | tau x | "
        + " | ".join(bodies)
        + " | optimum (held out) | deciding scenes (held out) |",
        "|---|---|---|" + "---|" * len(bodies) + "---|---|",
    ]
    for r in rows:
        margins = []
        for b in bodies:
            text = "-" if b not in r.margins else f"{r.margins[b]:+.3f}"
            margins.append(f"**{text}**" if b == r.holdout and b in r.margins else text)
        worst, best = r.deciding.get(r.holdout or "", ("-", "-"))
        deciding = "-" if worst == "-" else f"{worst} vs {best}"
        tau = "-" if r.tau_cross is None else f"{r.tau_cross:.3f}"
        optimum = "-" if r.optimum is None else f"{r.optimum:+.3f}"
        cells = [r.label, r.holdout or "-", tau, *margins, optimum, deciding]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join([*lines, ""])


def encoders_csv(rows: Sequence[EncoderRow]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["encoder", "holdout", "tau_cross", "body", "finish_margin"])
    for r in rows:
        for body, margin in (r.margins or {"": None}).items():
            writer.writerow([r.label, r.holdout or "", _num(r.tau_cross), body, _num(margin)])
    return buf.getvalue()


def figure_title(grid: dict[str, Any], name: str) -> str:
    """What the curves show, in words; the sweep's name (a folder name such as
    ``cpu-full``) and its one preset only as the provenance in brackets."""
    if grid.get("setting", "cross") == "cross":
        what = "Cross-embodiment RL: eval success on each body held out from pretraining"
    else:
        what = "RL with each reward: eval success on each body"
    presets = grid.get("axes", {}).get("presets", [])
    where = f"sweep {name}" + (f", {presets[0]} preset" if len(presets) == 1 else "")
    return f"{what} ({where})"


def markdown_table(rows: Sequence[Row], name: str, setting: str) -> str:
    tau = "held-out body vs the others" if setting == "cross" else "within the body"
    lines = [
        f"# {name}: results",
        "",
        f"Final success: mean ± std over seeds at the last evaluation all seeds reached; "
        f"steps to a level: first evaluation where the mean success reaches it. Kendall's "
        f"tau of the encoder: {tau}.",
        "",
        "| embodiment | algorithm | seeds | final success | final return | at step | "
        + " | ".join(f"steps to {t:.0%}" for t in THRESHOLDS)
        + " | Kendall's tau |",
        "|---|---|---|---|---|---|" + "---|" * len(THRESHOLDS) + "---|",
    ]
    for r in rows:
        seeds = f"{r.seeds}" if r.seeds == r.planned else f"{r.seeds} of {r.planned}"
        final = "-" if r.final_mean is None else f"{r.final_mean:.3f} ± {r.final_std:.3f}"
        ret = "-" if r.final_return is None else "{:.1f} ± {:.1f}".format(*r.final_return)
        step = "-" if r.final_step is None else f"{r.final_step:,}"
        reach = [_reach_text(r, t, md=True) for t in THRESHOLDS]
        tau_text = "-" if r.kendall_tau is None else f"{r.kendall_tau:.3f}"
        cells = [r.embodiment, r.label, seeds, final, ret, step, *reach, tau_text]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", f"![learning curves]({FIGURES[0]})", ""]
    return "\n".join(lines)


def csv_table(rows: Sequence[Row]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(
        ["embodiment", "algorithm", "label", "seeds", "seeds_planned", "final_step",
         "final_success_mean", "final_success_std", "final_return_mean", "final_return_std",
         *(f"steps_to_{round(t * 100)}" for t in THRESHOLDS), "kendall_tau"]
    )  # fmt: skip
    for r in rows:
        writer.writerow(
            [r.embodiment, r.algorithm, r.label, r.seeds, r.planned, _num(r.final_step),
             _num(r.final_mean), _num(r.final_std),
             *(_num(v) for v in (r.final_return or (None, None))),
             *(_reach_text(r, t, md=False) for t in THRESHOLDS), _num(r.kendall_tau)]
        )  # fmt: skip
    return buf.getvalue()


def per_seed_markdown(runs: Sequence[SeedRun], name: str) -> str:
    lines = [
        f"# {name}: success per seed",
        "",
        "Each RL run's evaluation success; '-': the run has not reached that step.",
    ]
    for emb in dict.fromkeys(r.embodiment for r in runs):
        panel = [r for r in runs if r.embodiment == emb]
        steps = _columns(sorted({s for r in panel for s, _ in r.points}))
        lines += ["", f"## {emb}", "",
                  "| run | " + " | ".join(_step_text(s) for s in steps) + " |",
                  "|---|" + "---|" * len(steps)]  # fmt: skip
        for run in panel:
            success = dict(run.points)
            values = [f"{success[s]:.2f}" if s in success else "-" for s in steps]
            lines.append(f"| {run.label} s{run.seed} | " + " | ".join(values) + " |")
    return "\n".join([*lines, ""])


def per_seed_csv(runs: Sequence[SeedRun]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["embodiment", "algorithm", "label", "seed", "step", "success"])
    for run in runs:
        for step, success in run.points:
            writer.writerow([run.embodiment, run.algorithm, run.label, run.seed, step,
                             f"{success:.4f}"])  # fmt: skip
    return buf.getvalue()


# -- internals ---------------------------------------------------------------------------
def _groups(plan: Plan, axes: dict[str, Any]) -> dict[tuple[str, str], tuple[str, list[Cell]]]:
    """(embodiment, line label) -> (algorithm, its RL cells), in the grid's axis order."""
    several_presets = len(axes.get("presets", [])) > 1
    found: dict[tuple[str, str], tuple[str, list[Cell]]] = {}
    for cell in plan.of_stage("train-rl"):
        for where in (cell.axes, *cell.also):
            label = where["algorithm"]
            if several_presets:
                label += f" ({where['preset']})"
            if where.get("variant"):
                label += f" [{where['variant']}]"
            found.setdefault((where["embodiment"], label), (where["algorithm"], []))[1].append(cell)
    order_e = {e: i for i, e in enumerate(axes.get("embodiments", []))}
    order_a = {a: i for i, a in enumerate(axes.get("algorithms", []))}
    return dict(
        sorted(
            found.items(),
            key=lambda kv: (order_e.get(kv[0][0], 99), order_a.get(kv[1][0], 99), kv[0][1]),
        )
    )


def _eval_points(plan: Plan, cell: Cell, key: str = "eval/success") -> list[tuple[int, float]]:
    """The RL cell's (step, ``key``) so far; none for a cell not evaluated yet."""
    from xirl_core.viz.learning_curves import eval_points

    try:
        return eval_points(plan.abs(cell.path), key)
    except RunError:
        return []


def _returns_at(plan: Plan, cells: list[Cell], step: int) -> tuple[float, float] | None:
    """Mean and std over the cells of ``eval/return`` at ``step``; None when a cell did
    not log one there (runs older than the return's logging)."""
    values = [dict(_eval_points(plan, cell, "eval/return")).get(step) for cell in cells]
    if any(v is None for v in values):
        return None
    return float(np.mean(values)), float(np.std(values))


def _tau(plan: Plan, cells: list[Cell], emb: str, setting: str) -> float | None:
    """The encoder's tau behind these RL cells (they share one; None for env rewards)."""
    values = [t for t in (_encoder_tau(plan, c, emb, setting) for c in cells) if t is not None]
    return sum(values) / len(values) if values else None


def _encoder_tau(plan: Plan, cell: Cell, emb: str, setting: str) -> float | None:
    if not cell.deps:
        return None
    goal = plan.by_id.get(cell.deps[0])
    if goal is None:
        return None
    part = "cross" if setting == "cross" else "within"
    for evaluation in plan.of_stage("eval-alignment"):
        if evaluation.deps == (goal.id,):
            try:
                report = json.loads(plan.abs(evaluation.path).read_text(encoding="utf-8"))
                value = ((report["embodiments"][emb] or {}).get(part) or {}).get("kendall_tau")
            except (OSError, ValueError, KeyError, TypeError):
                continue
            if value is not None:
                return float(value)
    encoder = plan.by_id.get(goal.deps[0]) if goal.deps else None
    if encoder is None or (read_record(plan.abs(encoder.record)) or {}).get("status") != "done":
        return None
    key = f"valid/tau_cross/{emb}" if setting == "cross" else f"valid/tau/{emb}"
    taus = [r[key] for r in read_metrics(plan.abs(encoder.path)) if key in r]
    return float(taus[-1]) if taus and taus[-1] is not None else None


def _reach_text(row: Row, threshold: float, md: bool) -> str:
    if row.final_step is None:
        return "-" if md else ""
    step = row.steps_to.get(threshold)
    if step is None:
        return NOT_REACHED
    return f"{step:,}" if md else str(step)


def _num(value: float | int | None) -> str:
    if value is None:
        return ""
    return str(value) if isinstance(value, int) else f"{value:.4f}"


def _columns(steps: list[int]) -> list[int]:
    """At most PER_SEED_COLUMNS of the evaluation steps, evenly, ending at the last."""
    every = -(-len(steps) // PER_SEED_COLUMNS)
    return steps[len(steps) - 1 :: -every][::-1]


def _step_text(step: int) -> str:
    return f"{step // 1000}k" if step % 1000 == 0 else f"{step:,}"
