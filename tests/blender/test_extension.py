"""The built extension zip validates, installs into headless Blender, registers and unregisters.

Runs Blender in a subprocess with its own BLENDER_USER_RESOURCES, so the install touches
neither the user's Blender nor the other tests' session.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import tomllib
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def extension_zip(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ext")
    run = subprocess.run(
        [sys.executable, str(REPO / "tools" / "build_extension.py"), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    zip_path = Path(run.stdout.strip().splitlines()[-1])
    assert zip_path.is_file()
    return zip_path


def test_zip_holds_the_addon_and_its_wheels_only(extension_zip):
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    names = set(zipfile.ZipFile(extension_zip).namelist())
    assert {"blender_manifest.toml", "__init__.py", "source_phong_addon/__init__.py"} <= names
    assert {w.removeprefix("./") for w in manifest["wheels"]} <= names
    assert not any(n.startswith(("tests/", "sample_vmts/", ".venv", "scripts/")) for n in names)
    assert not any("__pycache__" in n for n in names)


INSTALL_SCRIPT = textwrap.dedent(
    """
    import json, sys
    import bpy
    zip_path = sys.argv[-1]
    out = {}
    before = set(dir(bpy.types))
    res = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    out["install"] = sorted(res)
    module = "bl_ext.user_default.source_phong"
    out["enabled"] = module in bpy.context.preferences.addons
    out["added_types"] = sorted(set(dir(bpy.types)) - before)
    out["operator"] = hasattr(bpy.ops.import_scene, "source_phong_vmt")
    out["menu"] = any(getattr(f, "__name__", "") == "menu_func_import"
                      for f in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize())
    import os, glob
    out["wheel_modules"] = sorted({os.path.basename(p) for p in glob.glob(
        os.path.join(bpy.utils.user_resource("EXTENSIONS"), ".local", "lib", "python3*", "site-packages", "*"))})
    bpy.ops.preferences.addon_disable(module=module)
    out["enabled_after_disable"] = module in bpy.context.preferences.addons
    out["left_types"] = sorted(set(dir(bpy.types)) - before)
    print("RESULT" + json.dumps(out), flush=True)
    import os
    os._exit(0)  # bpy 4.2 segfaults in its exit teardown after registering classes
    """
)


def test_install_enable_disable_round_trip(extension_zip, tmp_path):
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "blender-user"))
    run = subprocess.run(
        [sys.executable, "-c", INSTALL_SCRIPT, str(extension_zip)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=tmp_path,
    )
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT")]
    assert run.returncode == 0 and lines, run.stdout[-3000:] + run.stderr[-3000:]
    out = json.loads(lines[-1][len("RESULT") :])
    assert out["install"] == ["FINISHED"]
    assert out["enabled"] is True
    assert "IMPORT_SCENE_OT_source_phong_vmt" in out["added_types"]
    assert "SOURCEPHONG_PT_material" in out["added_types"]
    assert out["operator"] is True
    assert out["menu"] is True
    assert {"srctools", "sourcepp"} <= set(out["wheel_modules"])
    assert out["enabled_after_disable"] is False
    assert out["left_types"] == []
