"""Package-wide rules: relative imports inside the package (it runs as bl_ext.<repo>.source_phong
inside Blender), and the command line's contract (help lists the commands, exit codes)."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "source_phong_addon"


def test_package_never_imports_itself_by_absolute_name():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            mods = []
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods = [node.module]
            offenders += [
                f"{path.relative_to(REPO)}:{node.lineno}" for m in mods if m.split(".")[0] == "source_phong_addon"
            ]
    assert offenders == []


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "source_phong_addon", *args], capture_output=True, text=True, cwd=REPO, timeout=120
    )


def test_help_lists_the_available_commands():
    from source_phong_addon import cli

    run = run_cli("--help")
    assert run.returncode == 0
    available = [name for name in cli.COMMANDS if cli._command_module(name) is not None]
    assert available, "no subcommand is implemented"
    for name in available:
        assert name in run.stdout


def test_console_script_is_installed():
    script = Path(sys.executable).with_name("source-phong")
    run = subprocess.run([str(script), "--version"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and run.stdout.startswith("source-phong ")


@pytest.mark.parametrize("args", [(), ("no-such-command",), ("--no-such-flag",)])
def test_bad_usage_exits_2(args):
    assert run_cli(*args).returncode == 2


def test_json_output_is_json():
    from source_phong_addon import cli

    if cli._command_module("inspect") is None:
        pytest.fail("inspect is not implemented")
    sample = REPO / "sample_vmts/materials/models/sample/constant_exponent.vmt"
    run = run_cli("inspect", str(sample), "--json")
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["shader"] == "vertexlitgeneric"
