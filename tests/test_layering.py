"""The import graph has no back-edge: nothing under core/, blender/ or harness/ imports the CLI
commands (commands/ call into them, never the other way)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "source_phong_addon"
LAYERS = ("core", "blender", "harness")


def command_imports(path: Path, package: Path = PACKAGE) -> list[str]:
    """Every import in ``path`` (a module of ``package``) that names the commands package."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    depth = len(path.relative_to(package).parts) - 1  # folders below the package root
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.startswith("source_phong_addon.commands")]
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level == 0:
                target = module
            elif node.level == depth + 1:  # relative to the package root
                target = f"source_phong_addon.{module}" if module else "source_phong_addon"
            else:
                continue
            names = [f"{target}.{a.name}" for a in node.names]
            if target.startswith("source_phong_addon.commands") or "source_phong_addon.commands" in names:
                found.append(f"line {node.lineno}: from {'.' * node.level}{module} import ...")
    return found


@pytest.mark.parametrize("layer", LAYERS)
def test_no_module_imports_the_commands(layer):
    files = sorted((PACKAGE / layer).rglob("*.py"))
    assert files
    offenders = {str(f.relative_to(PACKAGE)): hits for f in files if (hits := command_imports(f))}
    assert not offenders, f"modules importing commands/: {offenders}"


def test_the_check_sees_relative_and_absolute_imports(tmp_path):
    # a test that can fail: a module two levels down importing the commands is found, each way
    package = tmp_path / "source_phong_addon"
    probe = package / "harness" / "probe.py"
    probe.parent.mkdir(parents=True)
    probe.write_text("from ..commands.reference_cmd import reference\nfrom .. import commands\n"
                     "import source_phong_addon.commands.cli\nfrom ..core import model\n", encoding="utf-8")
    assert len(command_imports(probe, package)) == 3
