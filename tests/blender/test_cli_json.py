"""``--json``: stdout holds exactly one JSON document for every command (json.loads on all of it);
Blender's and the renderer's log lines go to stderr."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLE_DIR = REPO / "sample_vmts" / "materials" / "models" / "sample"
ENVMAP = SAMPLE_DIR / "envmap.vmt"
TINY = ["--resolution", "16", "--samples", "1"]


def run_json(*args: str, cwd: Path) -> tuple[object, subprocess.CompletedProcess]:
    run = subprocess.run([sys.executable, "-m", "source_phong_addon", *args, "--json"], capture_output=True,
                         text=True, cwd=cwd, timeout=600)
    assert run.returncode in (0, 1), run.stderr[-3000:]
    return json.loads(run.stdout), run  # the whole of stdout: one document, nothing before or after


def test_inspect_import_render_reference_compare_give_one_json_document(tmp_path):
    doc, _ = run_json("inspect", str(ENVMAP), cwd=tmp_path)
    assert doc["path"] if "path" in doc else doc
    doc, run = run_json("import", str(SAMPLE_DIR), "--out", str(tmp_path / "lib.blend"), "--quiet", cwd=tmp_path)
    assert doc["imported"] == len(list(SAMPLE_DIR.rglob("*.vmt")))
    assert "Saved" in run.stderr  # Blender's own log line went to stderr
    doc, run = run_json("render", str(ENVMAP), *TINY, "--out", str(tmp_path / "r.exr"), cwd=tmp_path)
    assert Path(doc["exr"]).is_file()
    doc, _ = run_json("reference", str(ENVMAP), "--scene", str(tmp_path / "r.json"), "--gbuffer",
                      str(tmp_path / "r.exr"), "--out", str(tmp_path / "ref.exr"), cwd=tmp_path)
    assert (tmp_path / "ref.exr").is_file()
    doc, _ = run_json("compare", str(ENVMAP), *TINY, "--out", str(tmp_path / "c.exr"), cwd=tmp_path)
    assert doc["metrics"]["pixels"] > 0
    doc, _ = run_json("render", str(SAMPLE_DIR / "derived"), *TINY, "--out", str(tmp_path / "sheet"), cwd=tmp_path)
    assert Path(doc["contact_sheet"]).is_file()


def test_the_import_summary_lists_each_files_warnings_missing_textures_and_unsupported(tmp_path):
    vmt = tmp_path / "materials" / "models" / "x.vmt"
    vmt.parent.mkdir(parents=True)
    vmt.write_text('"VertexLitGeneric"\n{\n "$basetexture" "models/absent"\n "$phong" "1"\n'
                   ' "$cloakpassenabled" "1"\n}\n')
    doc, _ = run_json("import", str(vmt), "--out", str(tmp_path / "lib.blend"), "--quiet", cwd=tmp_path)
    (entry,) = doc["files"]
    assert entry["path"] == str(vmt) and entry["material"] == "x"
    assert entry["missing_textures"] == ["base: models/absent"]
    assert "$cloakpassenabled" in entry["unsupported"]
    assert any("models/absent" in w for w in entry["warnings"])
    text = subprocess.run([sys.executable, "-m", "source_phong_addon", "import", str(vmt), "--out",
                           str(tmp_path / "lib2.blend"), "--quiet"], capture_output=True, text=True, cwd=tmp_path,
                          timeout=600).stdout
    assert "missing texture: base: models/absent" in text and "unsupported: $cloakpassenabled" in text


@pytest.mark.slow
def test_report_gives_one_json_document(tmp_path):
    doc, _ = run_json("report", "--quick", "--out", str(tmp_path / "rep"), "--materials", "1", "--engine",
                      "cycles", "--resolution", "16", cwd=tmp_path)
    assert "specular_summary" in doc


def test_a_usage_error_with_json_is_one_json_document_too(tmp_path):
    run = subprocess.run([sys.executable, "-m", "source_phong_addon", "import", str(tmp_path / "missing.vmt"),
                          "--out", str(tmp_path / "x.blend"), "--json"], capture_output=True, text=True, cwd=tmp_path,
                         timeout=300)
    assert run.returncode == 2 and "no such file" in run.stderr
    assert json.loads(run.stdout) == {"error": f"{tmp_path / 'missing.vmt'}: no such file or folder", "exit_code": 2}
