"""What a folder is: a dataset, a pretraining run, an RL run, a sweep, or none of these.

Every command takes folders, and the four kinds look alike from outside (a
``config.yaml`` in both kinds of run, ``metadata.json`` too). Given the wrong kind, a
command used to fail deep inside, with a ``KeyError`` or a dump of validation errors
of a config it was never meant to read. ``refuse_other_kind`` is called before a
folder is read, and names what the folder is and what makes the kind needed:
"runs/rl/x is an RL run; this needs a pretraining run (made by `xirl pretrain`)".
A folder of none of the kinds (missing, empty, the user's own files) is left to the
caller, whose message knows what it expected there.

Only marker files are looked at (and the top-level keys of ``config.yaml``), so the
check is cheap and never fails on a damaged file: that is for the reader to report.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from xirl_core.errors import XirlError

DATASET = "dataset"
PRETRAINING_RUN = "pretraining run"
RL_RUN = "RL run"
SWEEP = "sweep"
NAMED = {
    DATASET: "a dataset",
    PRETRAINING_RUN: "a pretraining run",
    RL_RUN: "an RL run",
    SWEEP: "a sweep",
}
MADE_BY = {
    DATASET: "xirl collect",
    PRETRAINING_RUN: "xirl pretrain",
    RL_RUN: "xirl train-rl",
    SWEEP: "xirl sweep",
}
CONFIG_FILE = "config.yaml"  # of both kinds of run (xirl_core.run_folder names the rest)
# The marker files of a dataset and a sweep (data.manifest.MANIFEST_NAME and
# sweep.plan.PLAN_FILE), named here so that looking costs no import of their packages.
DATASET_FILE = "dataset.json"
SWEEP_FILE = "sweep.json"
SPLIT_DIRS = ("train", "valid")
# Top-level config keys only one kind of run has (RLConfig's, PretrainConfig's).
RL_KEYS = frozenset({"sac", "reward", "num_envs"})
PRETRAIN_KEYS = frozenset({"algo", "model", "optim"})


def folder_kind(path: Path) -> str | None:
    """The kind of folder ``path`` is, or None (not a folder, or none of the kinds)."""
    path = Path(path)
    if not path.is_dir():
        return None
    if (path / SWEEP_FILE).is_file():
        return SWEEP
    keys = _config_keys(path / CONFIG_FILE)
    if keys & RL_KEYS:
        return RL_RUN
    if keys & PRETRAIN_KEYS:
        return PRETRAINING_RUN
    if (path / DATASET_FILE).is_file() or any((path / s).is_dir() for s in SPLIT_DIRS):
        return DATASET
    return None


def other_kind_message(path: Path, wanted: str) -> str | None:
    """The refusal of ``path`` where a ``wanted`` folder is needed, if ``path`` is a
    folder of another kind; None otherwise."""
    kind = folder_kind(path)
    if kind is None or kind == wanted:
        return None
    return f"{path} is {NAMED[kind]}; this needs {NAMED[wanted]} (made by `{MADE_BY[wanted]}`)"


def refuse_other_kind(path: Path, wanted: str, error: type[Exception] | None = None) -> None:
    """Raise ``error`` (default ``XirlError``) if ``path`` is a folder of a kind other
    than ``wanted``; a folder of that kind, or of none, passes."""
    message = other_kind_message(path, wanted)
    if message is not None:
        raise (error or XirlError)(message)


def _config_keys(path: Path) -> frozenset[str]:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return frozenset()
    return frozenset(map(str, data)) if isinstance(data, dict) else frozenset()
