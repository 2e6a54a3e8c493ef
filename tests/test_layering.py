"""The three layers import only downwards: xirl_cli -> xirl_core -> xmagical."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {"xmagical": {"xirl_core", "xirl_cli"}, "xirl_core": {"xirl_cli"}}


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_does_not_import_the_layers_above(package):
    files = sorted((ROOT / package).rglob("*.py"))
    assert files, package
    offenders = {
        str(f.relative_to(ROOT)): sorted(imported_packages(f) & FORBIDDEN[package]) for f in files
    }
    assert not {f: bad for f, bad in offenders.items() if bad}


def test_the_scan_sees_imports(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("import xirl_cli.main\nfrom xirl_core.data import x\nfrom . import y\n")
    assert imported_packages(probe) == {"xirl_cli", "xirl_core"}
