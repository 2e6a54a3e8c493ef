"""``xirl collect`` from the command line: a small run, its summary, and one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from xirl_cli.main import app

TINY = ["--image-size", "32", "--policy", "random", "--max-steps", "4", "--num-demos", "3"]


def run(*args: str):
    return CliRunner().invoke(app, ["collect", *args])


def test_collect_writes_dataset_and_prints_summary(tmp_path):
    out = tmp_path / "ds"
    result = run("--embodiments", "longstick,gripper", "--out", str(out), "--workers", "2", *TINY)
    assert result.exit_code == 0, result.output
    assert f"dataset: {out}" in result.stdout
    lines = {line.split()[0]: line.split() for line in result.stdout.splitlines()}
    assert lines["longstick"][1:7] == ["3", "3", "0", "3", "0", "0"]
    assert lines["gripper"][1] == "3" and result.stdout.count("4.0 ± 0.0") == 2
    manifest = json.loads((out / "dataset.json").read_text())
    assert list(manifest["embodiments"]) == ["gripper", "longstick"]
    assert manifest["settings"]["image_size"] == 32


def test_collect_mp4_and_overwrite(tmp_path):
    out = str(tmp_path / "ds")
    assert run("--embodiments", "shortstick", "--out", out, *TINY).exit_code == 0
    refused = run("--embodiments", "shortstick", "--out", out, "--format", "mp4", *TINY)
    assert refused.exit_code == 1 and "format: 'png' -> 'mp4'" in refused.stderr
    ok = run("--embodiments", "shortstick", "--out", out, "--format", "mp4", "--overwrite", *TINY)
    assert ok.exit_code == 0, ok.output
    assert sorted(p.name for p in (tmp_path / "ds" / "train" / "shortstick").glob("*.mp4")) == [
        "0.mp4",
        "1.mp4",
        "2.mp4",
    ]


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--embodiments", "longstick,wheel"], ["--embodiments", "'wheel'", "known: gripper"]),
        (["--num-demos", "-2"], ["--num-demos", "-2", "greater than or equal to 1"]),
        (["--num-demos", "0"], ["--num-demos", "0", "greater than or equal to 1"]),
        (["--valid-fraction", "1.5"], ["--valid-fraction", "1.5", "less than 1"]),
        (["--variant", "TestWind"], ["--variant", "TestWind", "known: Demo"]),
        (["--view", "top"], ["--view", "'top'", "'allo' or 'ego'"]),
        (["--out", "{file}/ds"], ["cannot write", "{file}"]),
        (["--image-size", "48"], ["settings", "image_size: 32 -> 48"]),
    ],
)
def test_bad_input_is_one_error_line(tmp_path, args, needles):
    file = tmp_path / "a_file"
    file.write_text("")
    existing = tmp_path / "ds"
    assert run("--embodiments", "longstick", "--out", str(existing), *TINY).exit_code == 0
    args = [a.replace("{file}", str(file)) for a in args]
    base = ["--embodiments", "longstick", "--out", str(existing), *TINY]
    result = run(*base, *args)  # later flags win
    assert result.exit_code == 1, result.output
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1
    assert "Traceback" not in result.output
    for needle in needles:
        assert needle.replace("{file}", str(file)) in result.stderr


def xirl(*args: str) -> subprocess.CompletedProcess:
    """The console script's entry point, as `xirl ARGS` runs it."""
    code = "from xirl_cli.main import run; run()"
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=60
    )


def test_console_script_prints_no_traceback(tmp_path):
    proc = xirl("collect", "--embodiments", "wheel", "--out", str(tmp_path))
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "unknown embodiment 'wheel'" in proc.stderr


@pytest.mark.parametrize(
    "args, needle",
    [
        (["collect", "--num-demos", "abc"], "Invalid value for '--num-demos'"),
        (["collect", "--bogus"], "No such option: --bogus"),
        (["nosuch"], "No such command 'nosuch'"),
    ],
)
def test_command_line_mistakes_are_one_line(args, needle):
    proc = xirl(*args)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1, proc.stderr
    assert needle in proc.stderr


def test_help_lists_subcommands_and_version_prints():
    help_text = xirl("--help").stdout
    assert "collect" in help_text and "visualize" in help_text
    bare = xirl()
    assert bare.returncode == 0 and "collect" in bare.stdout
    version = xirl("--version")
    assert version.returncode == 0 and version.stdout.startswith("xirl ")
