"""The three layers import only downwards: xirl_cli -> xirl_core -> xmagical; and inside
the core, the packages that use a pretraining run do not import the trainer, nor the
data package RL."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {"xmagical": {"xirl_core", "xirl_cli"}, "xirl_core": {"xirl_cli"}}
# Inside the core: folder -> the modules (and their submodules) its files must not import.
# The reward, evaluation, the plots and RL read a pretraining run through
# xirl_core.encoder_runs, never through the trainer; data sits below RL.
CORE_FORBIDDEN = {
    "xirl_core/reward": {"xirl_core.pretrain"},
    "xirl_core/evaluation": {"xirl_core.pretrain"},
    "xirl_core/viz": {"xirl_core.pretrain"},
    "xirl_core/rl": {"xirl_core.pretrain"},
    "xirl_core/data": {"xirl_core.rl"},
}
# The one import across those lines on purpose: ``collect --policy checkpoint:PATH``
# records demos with a trained SAC policy, loaded (lazily) from RL.
ALLOWED = {("xirl_core/data/collect.py", "xirl_core.rl.checkpoint_policy")}


def imported_modules(path: Path) -> set[str]:
    """The absolute module names ``path`` imports, at the top or inside a function."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            # ``from xirl_core import pretrain`` imports the module xirl_core.pretrain
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def imported_packages(path: Path) -> set[str]:
    return {name.split(".")[0] for name in imported_modules(path)}


def is_within(name: str, module: str) -> bool:
    return name == module or name.startswith(f"{module}.")


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_does_not_import_the_layers_above(package):
    files = sorted((ROOT / package).rglob("*.py"))
    assert files, package
    offenders = {
        str(f.relative_to(ROOT)): sorted(imported_packages(f) & FORBIDDEN[package]) for f in files
    }
    assert not {f: bad for f, bad in offenders.items() if bad}


@pytest.mark.parametrize("folder", sorted(CORE_FORBIDDEN))
def test_core_package_keeps_to_its_side(folder):
    files = sorted((ROOT / folder).rglob("*.py"))
    assert files, folder
    offenders = {}
    for f in files:
        rel = str(f.relative_to(ROOT))
        bad = sorted(
            name
            for name in imported_modules(f)
            if any(is_within(name, m) for m in CORE_FORBIDDEN[folder])
            and not any(rel == allowed and is_within(name, m) for allowed, m in ALLOWED)
        )
        if bad:
            offenders[rel] = bad
    assert not offenders


def test_the_allowed_imports_exist():
    """An exception that no longer happens goes from ``ALLOWED``."""
    for rel, name in ALLOWED:
        assert name in imported_modules(ROOT / rel), (rel, name)


def test_the_scan_sees_imports(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text(
        "import xirl_cli.main\nfrom xirl_core.data import x\nfrom . import y\n"
        "def f():\n    from xirl_core import pretrain\n"
    )
    assert imported_packages(probe) == {"xirl_cli", "xirl_core"}
    assert imported_modules(probe) >= {"xirl_core.data.x", "xirl_core.pretrain"}
    assert is_within("xirl_core.pretrain.trainer", "xirl_core.pretrain")
    assert not is_within("xirl_core.pretrained", "xirl_core.pretrain")
