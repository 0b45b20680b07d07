"""The bpy-free core imports with plain Python + numpy and never imports bpy."""

import ast
import subprocess
import sys
from pathlib import Path

CORE = Path(__file__).resolve().parents[2] / "source_phong_addon" / "core"


def test_core_sources_never_import_bpy():
    offenders = []
    for path in sorted(CORE.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            offenders += [
                f"{path.name}:{node.lineno} {n}"
                for n in names
                if n.split(".")[0] in ("bpy", "bmesh", "mathutils", "bpy_extras")
            ]
    assert offenders == []


def test_core_imports_in_a_process_without_bpy():
    code = (
        "import sys, importlib, pkgutil\n"
        "sys.modules['bpy'] = None\n"  # any import of bpy now raises ImportError
        "import source_phong_addon.core as core\n"
        "for m in pkgutil.walk_packages(core.__path__, 'source_phong_addon.core.'):\n"
        "    importlib.import_module(m.name)\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=CORE.parents[1])
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
