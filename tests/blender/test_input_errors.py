"""Bad input through the operator (an error report, nothing imported) and the CLI (exit 2)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.core.test_input_files import bad_inputs

REPO = Path(__file__).resolve().parents[2]
CASES = ["readme", "vtf", "garbage", "prose", "empty", "no extension", "missing", "empty folder"]


def _imported(bpy) -> list:
    return [m for m in bpy.data.materials if "source_phong_vmt" in m]


@pytest.mark.parametrize("case", CASES)
def test_operator_reports_bad_input_and_imports_nothing(addon, empty_scene, tmp_path, case, capsys):
    bpy = addon
    path, words = bad_inputs(tmp_path)[case]
    if path.is_dir() or not path.exists():
        kwargs = {"directory": str(path), "filepath": str(path)}
    else:
        kwargs = {"directory": str(path.parent), "files": [{"name": path.name}]}
    with pytest.raises(RuntimeError, match=words):  # bpy.ops raises on an ERROR report
        bpy.ops.import_scene.source_phong_vmt(**kwargs)
    assert _imported(bpy) == []


def test_operator_with_no_path_does_not_import_the_working_directory(addon, empty_scene, monkeypatch):
    bpy = addon
    monkeypatch.chdir(REPO / "sample_vmts" / "materials" / "models" / "sample")  # full of VMTs
    with pytest.raises(RuntimeError, match="empty path"):
        bpy.ops.import_scene.source_phong_vmt(directory="", filepath="")
    assert _imported(bpy) == []


def test_operator_file_filter_shows_vmt(addon):
    bpy = addon
    op = bpy.ops.import_scene.source_phong_vmt.get_rna_type()
    assert op.properties["filter_glob"].default == "*.vmt"


@pytest.mark.parametrize("case", CASES)
def test_cli_import_of_bad_input_exits_2(tmp_path, case):
    path, words = bad_inputs(tmp_path)[case]
    out = tmp_path / "lib.blend"
    run = subprocess.run([sys.executable, "-m", "source_phong_addon", "import", str(path), "--out", str(out)],
                         capture_output=True, text=True, cwd=REPO, timeout=300)
    assert run.returncode == 2, run.stderr[-2000:]
    assert words in run.stderr and str(path) in run.stderr
    assert not out.exists()


def test_cli_import_of_an_empty_path_exits_2(tmp_path):
    out = tmp_path / "lib.blend"
    run = subprocess.run([sys.executable, "-m", "source_phong_addon", "import", "", "--out", str(out)],
                         capture_output=True, text=True, cwd=REPO / "sample_vmts", timeout=300)
    assert run.returncode == 2 and "empty path" in run.stderr
    assert not out.exists()


@pytest.mark.parametrize("command", ["render", "compare"])
@pytest.mark.parametrize("case", ["readme", "garbage", "prose"])
def test_other_commands_refuse_a_file_that_is_not_a_vmt(tmp_path, command, case):
    path, words = bad_inputs(tmp_path)[case]
    run = subprocess.run([sys.executable, "-m", "source_phong_addon", command, str(path), "--out",
                          str(tmp_path / "x.exr")], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert run.returncode == 2 and words in run.stderr, run.stderr[-2000:]
    assert not (tmp_path / "x.exr").exists()
