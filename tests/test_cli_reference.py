"""docs/cli.md is generated from the typer app (xirl_cli/reference.py) and kept current."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import pytest
import typer

from xirl_cli import reference
from xirl_cli.main import app

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "cli.md"


def command_paths(app: typer.Typer, prog_name: str = "xirl") -> list[str]:
    """Every command path of ``app`` the generator walks: "xirl", "xirl collect"..."""
    root = typer.main.get_command(app)
    return [
        ctx.command_path for _, ctx in reference.walk(root, reference.root_context(root, prog_name))
    ]


def registered_paths(typer_app: typer.Typer, prefix: str) -> list[str]:
    """Command paths read off typer's own registrations, not the click tree the
    generator walks, so a command the generator skipped would be noticed."""
    paths = []
    for info in typer_app.registered_commands:
        if not info.hidden:
            name = info.name or info.callback.__name__.replace("_", "-")
            paths.append(f"{prefix} {name}")
    for group in typer_app.registered_groups:
        paths.append(f"{prefix} {group.name}")
        paths += registered_paths(group.typer_instance, f"{prefix} {group.name}")
    return paths


def test_docs_cli_md_is_current():
    expected = reference.render(app)
    actual = PAGE.read_text(encoding="utf-8") if PAGE.is_file() else ""
    assert actual == expected, f"docs/cli.md is stale; regenerate it: {reference.REGENERATE}"


def test_every_registered_command_has_a_section():
    text = reference.render(app)
    headings = {line.lstrip("#").strip() for line in text.splitlines() if line.startswith("#")}
    expected = registered_paths(app, "xirl")
    assert len(expected) >= 11  # 5 commands, the visualize group and its 5 subcommands
    missing = [p for p in expected if p not in headings]
    assert not missing, f"commands without a section in the reference: {missing}"
    assert sorted(command_paths(app)) == sorted(["xirl", *expected])


def test_the_page_does_not_depend_on_the_terminal(monkeypatch):
    first = reference.render(app)
    monkeypatch.setenv("COLUMNS", "30")
    monkeypatch.setenv("TERM", "dumb")
    monkeypatch.setenv("TYPER_USE_RICH", "0")
    assert reference.render(app) == first


# -- behaviour on a tiny app -----------------------------------------------------------
def tiny_app() -> typer.Typer:
    tiny = typer.Typer(help="A tiny tool.")

    @tiny.command("fit")
    def fit(
        data: Annotated[Path, typer.Argument(metavar="DATA", help="Where the videos are.")],
        when: Annotated[int, typer.Option(default_factory=lambda: 7, help="Computed.")],
        out: Annotated[Path, typer.Option("--out", "-o", help="Run folder.")] = Path("runs/a"),
        steps: Annotated[int, typer.Option(help="Steps | iterations.")] = 10,
        tags: Annotated[list[str] | None, typer.Option("--tag", help="Repeatable.")] = None,
        fast: Annotated[bool, typer.Option("--fast", help="Go fast.")] = False,
        color: Annotated[bool, typer.Option("--color/--no-color", help="Colours.")] = True,
        secret: Annotated[int, typer.Option(hidden=True)] = 3,
    ) -> None:
        """Fit a model.

        A second paragraph, wrapped
        over two lines.
        """

    @tiny.command("ghost", hidden=True)
    def ghost() -> None:
        """Not shown."""

    plot = typer.Typer(help="Draw things.")

    @plot.command("curve")
    def curve(run: Annotated[list[Path], typer.Argument(help="Runs.")]) -> None:
        """Draw a curve."""

    tiny.add_typer(plot, name="plot")
    return tiny


def test_tiny_app_rows_usage_and_help():
    text = reference.render(tiny_app(), prog_name="tiny", regenerate="make docs")
    lines = text.splitlines()
    assert lines[0] == "# `tiny` command reference"
    assert "Generated from the typer app by `make docs`; do not edit by hand." in lines
    assert "## tiny fit" in lines and "## tiny plot" in lines and "### tiny plot curve" in lines
    assert "tiny fit [OPTIONS] {DATA}" in lines
    assert "A second paragraph, wrapped over two lines." in lines
    assert "| `DATA` | path | required | Where the videos are. |" in lines
    assert "| `--out`, `-o` | path | runs/a | Run folder. |" in lines
    assert "| `--steps` | int | 10 | Steps \\| iterations. |" in lines
    assert "| `--tag` | list[str] |  | Repeatable. |" in lines
    assert "| `--fast` | flag | off | Go fast. |" in lines
    assert "| `--color` / `--no-color` | flag | --color | Colours. |" in lines
    assert "| `--when` | int | (computed) | Computed. |" in lines
    assert "- [`tiny plot curve`](#tiny-plot-curve): Draw a curve." in lines
    assert "ghost" not in text and "secret" not in text
    assert text.endswith("|\n") or text.endswith(".\n")
    assert not text.endswith("\n\n")


def test_tiny_app_command_paths():
    assert command_paths(tiny_app(), "tiny") == [
        "tiny",
        "tiny fit",
        "tiny plot",
        "tiny plot curve",
    ]


def test_a_plain_click_tree_reads_alike():
    click = pytest.importorskip("click")

    @click.group(help="Root.")
    def root() -> None: ...

    @root.command(help="Go.")
    @click.option("--mode", type=click.Choice(["a", "b"]), default="a", help="Mode.")
    @click.option("--n", type=int, default=2, help="Count.")
    @click.option("--path", type=click.Path(), default=Path("x/y"), help="Where.")
    @click.option("--key", multiple=True, help="Keys.")
    def go(mode: str, n: int, path: str, key: tuple[str, ...]) -> None: ...

    lines = reference.render_command(root, "r").splitlines()
    assert "| `--mode` | a\\|b | a | Mode. |" in lines
    assert "| `--n` | int | 2 | Count. |" in lines
    assert "| `--path` | path | x/y | Where. |" in lines
    assert "| `--key` | list[str] |  | Keys. |" in lines


def test_anchor_matches_github_headings():
    assert reference.anchor("xirl embed-goal") == "xirl-embed-goal"
    assert reference.anchor("xirl visualize reward") == "xirl-visualize-reward"


# -- the command line ------------------------------------------------------------------
def test_write_then_check(tmp_path, capsys):
    page = tmp_path / "cli.md"
    assert reference.main(["--write", str(page)]) == 0
    assert page.read_text(encoding="utf-8") == reference.render(app)
    assert not [p for p in tmp_path.iterdir() if p.name != "cli.md"]  # no temporary left
    assert reference.main(["--check", str(page)]) == 0
    capsys.readouterr()

    page.write_text(page.read_text(encoding="utf-8") + "edited\n", encoding="utf-8")
    assert reference.main(["--check", str(page)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert err.startswith("error: ") and reference.REGENERATE in err


def test_check_of_a_missing_page(tmp_path, capsys):
    assert reference.main(["--check", str(tmp_path / "none.md")]) == 1
    assert "does not exist" in capsys.readouterr().err


def test_stdout(capsys):
    assert reference.main([]) == 0
    assert capsys.readouterr().out == reference.render(app)
