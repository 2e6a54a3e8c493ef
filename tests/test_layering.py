"""The three layers import only downwards: xirl_cli -> xirl_core -> xmagical; inside
the core, the packages that use a pretraining run do not import the trainer, nor the
data package RL; and ``xirl_core.config`` is a leaf of xirl_core."""

from __future__ import annotations

import ast
import subprocess
import sys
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
# The one module imported across those lines on purpose: ``collect --policy checkpoint:PATH``
# records demos with a trained SAC policy, found and loaded (lazily) by RL's module.
ALLOWED = {("xirl_core/data/collect.py", "xirl_core.rl.checkpoint_policy")}
OURS = ("xirl_core", "xirl_cli")
# What xirl_core.config may import of ours besides its own modules: small leaf modules,
# which import nothing of ours but the errors (so nothing comes back in through them).
# (xmagical, the layer below, imports nothing of ours either.)
CONFIG_LEAVES = {"xirl_core.errors", "xirl_core.registry", "xirl_core.io"}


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


def ours(module: str) -> bool:
    return module.split(".")[0] in OURS


def module_file(module: str) -> Path:
    path = ROOT / Path(*module.split("."))
    return path / "__init__.py" if path.is_dir() else path.with_suffix(".py")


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


def test_config_imports_nothing_of_ours_but_config_and_leaf_modules():
    """No cycle through the configs (algos <-> config.pretrain, config.collect <->
    rl.checkpoint_policy), and no I/O of other modules in a validator: names of
    registries come from names registries in config (``implemented_by`` below)."""
    files = sorted((ROOT / "xirl_core" / "config").rglob("*.py"))
    assert files
    offenders = {}
    for f in files:
        bad = {
            m
            for m in imported_modules(f)
            if ours(m) and m != "xirl_core" and not m.startswith("xirl_core.config")
        }
        bad = {m for m in bad if m not in CONFIG_LEAVES and module_file(m).exists()}
        if bad:
            offenders[str(f.relative_to(ROOT))] = sorted(bad)
    assert not offenders


@pytest.mark.parametrize("module", sorted(CONFIG_LEAVES))
def test_the_leaf_modules_config_uses_are_leaves(module):
    path = module_file(module)
    imported = {m for m in imported_modules(path) if ours(m) and module_file(m).exists()}
    assert imported <= {"xirl_core.errors"}, (module, imported)


def test_the_configs_load_without_torch():
    code = (
        "import sys, xirl_core.config.pretrain, xirl_core.config.rl, xirl_core.config.collect;"
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr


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
    probe.write_text("import xirl_cli.main\ndef f():\n    from xirl_core.algos import ALGORITHMS\n")
    assert imported_modules(probe) == {
        "xirl_cli.main",
        "xirl_core.algos",
        "xirl_core.algos.ALGORITHMS",
    }
