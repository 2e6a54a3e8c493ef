"""The three layers import only downwards: xirl_cli -> xirl_core -> xmagical; and
``xirl_core.config`` is a leaf of xirl_core."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {"xmagical": {"xirl_core", "xirl_cli"}, "xirl_core": {"xirl_cli"}}
OURS = ("xirl_core", "xirl_cli")
# What xirl_core.config may import of ours besides its own modules: small leaf modules,
# which import nothing of ours but the errors (so nothing comes back in through them).
# (xmagical, the layer below, imports nothing of ours either.)
CONFIG_LEAVES = {"xirl_core.errors", "xirl_core.registry", "xirl_core.io"}


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def imported_modules(path: Path) -> set[str]:
    """Every module ``path`` imports, anywhere in it (functions included), by its full
    name; ``from a import b`` counts as both a and a.b (b may be a module)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: a relative import"
            assert node.module is not None
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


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


def test_config_imports_nothing_of_ours_but_config_and_leaf_modules():
    """No cycle through the configs (algos <-> config.pretrain, config.collect <->
    rl.policy_player), and no I/O of other modules in a validator: names of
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
        "def f():\n    from xirl_core.algos import ALGORITHMS\n"
    )
    assert imported_packages(probe) == {"xirl_cli", "xirl_core"}
    probe.write_text("import xirl_cli.main\ndef f():\n    from xirl_core.algos import ALGORITHMS\n")
    assert imported_modules(probe) == {
        "xirl_cli.main",
        "xirl_core.algos",
        "xirl_core.algos.ALGORITHMS",
    }
