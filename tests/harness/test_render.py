"""Renders in Cycles and EEVEE against the model on the render's own G-buffer (Source-exact's
bound, docs/report.md: within 2/255 per channel, sRGB 8-bit, on every non-silhouette pixel).
Renders are small and few; EEVEE runs in a subprocess under a timeout (blender_headless.md)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from source_phong_addon.core.params import Exponent, Rim, SourceMaterial, TextureSlot
from source_phong_addon.core.texture import Texture

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_vmts" / "materials" / "models" / "sample"
EEVEE_TIMEOUT = 180


def textured_material() -> tuple[SourceMaterial, dict[str, Texture]]:
    """Smooth procedural base + bump (with a varying mask), rim, tint: all three light kinds."""
    n = 32
    u = np.linspace(0.0, 1.0, n)
    base = np.ones((n, n, 4))
    base[..., 0] = 0.6 + 0.3 * np.sin(u * 6)[None]
    base[..., 1] = 0.5
    base[..., 2] = 0.3 + 0.2 * np.cos(u * 4)[:, None]
    bump = np.ones((n, n, 4))
    bump[..., 0] = 0.5 + 0.1 * np.sin(u * 12)[None]
    bump[..., 1] = 0.5 + 0.1 * np.cos(u * 9)[:, None]
    bump[..., 3] = 0.5 + 0.5 * np.cos(u * 3)[:, None]
    slots = {"base": TextureSlot("base", "t/base", "sRGB"), "bump": TextureSlot("bump", "t/bump", "raw")}
    m = SourceMaterial(path="textured.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                       exponent=Exponent("constant", 20.0), boost=2.0, fresnel_ranges=(0.2, 0.5, 1.0),
                       tint=(1.0, 0.9, 0.8), rim=Rim(True, 3.0, 1.5, 0.0), textures=slots)
    tex = {"base": Texture("t/base", "base", "sRGB", base[None].astype(np.float32), source_file="t/base"),
           "bump": Texture("t/bump", "bump", "raw", bump[None].astype(np.float32), source_file="t/bump")}
    return m, tex


def _check(material, textures, tmp_path, scene="sphere", resolution=32, uber=False):
    from source_phong_addon.harness.compare import compare_render
    from source_phong_addon.harness.render import render_material

    result = render_material(material, textures, scene_name=scene, engine="cycles", resolution=resolution,
                             out=tmp_path / "r.exr", uber=uber)
    metrics = compare_render(material, textures, result.exr, result.json)
    assert metrics.pixels > resolution * resolution // 8, metrics
    assert metrics.passes(), metrics.summary()
    return result, metrics


@pytest.mark.render
@pytest.mark.parametrize("scene", ["sphere", "plane"])
def test_cycles_textured_material_matches_the_model(empty_scene, tmp_path, scene):
    m, tex = textured_material()
    result, metrics = _check(m, tex, tmp_path, scene=scene)
    beauty = result.layers["beauty"][result.layers["coverage"][..., 0] > 0.5]
    assert beauty[:, :3].max() > 0.3  # it is lit, not trivially black


@pytest.mark.render
def test_cycles_uber_group_gives_the_same_image(empty_scene, tmp_path):
    m, tex = textured_material()
    special, _ = _check(m, tex, tmp_path)
    uber, _ = _check(m, tex, tmp_path / "uber", uber=True)
    assert "uber" in uber.node_group and "uber" not in special.node_group
    assert np.abs(special.layers["beauty"] - uber.layers["beauty"]).max() < 1e-4


@pytest.mark.render
@pytest.mark.parametrize("name", ["exponent_texture_albedo_rim", "lightwarp", "phongwarp", "basealpha_mask", "envmap"])
def test_cycles_sample_material_matches_the_model(empty_scene, tmp_path, name):
    from source_phong_addon.core.ingest import load

    m, tex, _ = load(SAMPLES / f"{name}.vmt")
    _check(m, tex, tmp_path)


@pytest.mark.render
def test_exr_and_json_are_the_scene_and_gbuffer_formats(empty_scene, tmp_path):
    """OUT.json is a source-phong-scene/1 file naming OUT.exr's channels (docs/formats.md), read back
    by core.scene into the same G-buffer the harness compared with."""
    from source_phong_addon.core.scene import SCENE_FORMAT, read_exr, read_gbuffer, read_scene

    m, tex = textured_material()
    result, _ = _check(m, tex, tmp_path, resolution=24)
    assert json.loads(result.json.read_text())["format"] == SCENE_FORMAT
    scene = read_scene(result.json)
    assert scene.gbuffer_file == result.exr.name and scene.resolution == (24, 24)
    assert scene.gbuffer["position"].hi == ("ViewLayer.sp_pos_hi.R", "ViewLayer.sp_pos_hi.G", "ViewLayer.sp_pos_hi.B")
    assert scene.gbuffer["beauty"].channels[0] == "ViewLayer.Combined.R"
    assert [light.type for light in scene.lights] == ["point", "directional", "spot"]
    assert len(scene.ambient_cube.colors) == 6 and scene.camera.position[1] == pytest.approx(-4.5)
    assert scene.notes["node_group"] == result.node_group
    gb, beauty = read_gbuffer(result.exr, scene.gbuffer)
    assert np.array_equal(gb.position, result.gbuffer.position) and np.array_equal(beauty, result.layers["beauty"])
    assert "ViewLayer.Combined.A" in read_exr(result.exr)
    cov = gb.coverage > 0.5
    # the interpolated per-vertex frame, not renormalised: a little shorter than 1 inside each facet
    assert gb.normal is None
    n_len = np.linalg.norm(gb.vertex_normal[cov], axis=-1)
    assert n_len.max() <= 1.0 + 1e-6 and n_len.min() > 0.99
    assert np.abs(np.sum(gb.vertex_normal * gb.tangent, axis=-1)[cov]).max() < 0.05  # S is across N
    assert set(np.unique(np.round(gb.binormal_sign[cov]))) <= {-1.0, 1.0}
    # positions lie on the faceted unit sphere (the hi/lo split keeps them exact)
    radius = np.linalg.norm(gb.position[cov], axis=-1)
    assert radius.max() <= 1.0 + 1e-5 and radius.min() > 0.997  # facets of the 64 x 32 sphere


def _cli(args, timeout):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "source_phong_addon", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.render
def test_render_then_reference_command_then_compare(tmp_path):
    """`render` -> `reference MATERIAL --scene OUT.json --gbuffer OUT.exr --out REF.exr` -> compare:
    the reference command evaluates the model on the render's own G-buffer (within 2/255)."""
    from source_phong_addon.harness.compare import compare_files

    vmt = SAMPLES / "envmap.vmt"
    out, ref = tmp_path / "r.exr", tmp_path / "ref.exr"
    proc = _cli(["render", str(vmt), "--resolution", "32", "--out", str(out)], 120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = _cli(["reference", str(vmt), "--scene", str(out.with_suffix(".json")), "--gbuffer", str(out),
                 "--out", str(ref), "--json"], 120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    summary = json.loads(proc.stdout[proc.stdout.index("{"):])
    assert summary["pixels"] > 200 and summary["terms"]["envmap"]["max"][2] > 0.1  # the envmap term is on
    metrics = compare_files(out, out.with_suffix(".json"), ref)
    assert metrics.pixels > 200 and metrics.passes(), metrics.summary()


def _eevee_compare(vmt: Path, out: Path) -> dict:
    proc = _cli(["compare", str(vmt), "--engine", "eevee", "--resolution", "32", "--json", "--out", str(out)],
                EEVEE_TIMEOUT)
    assert "{" in proc.stdout, proc.stderr[-2000:]
    payload = json.loads(proc.stdout[proc.stdout.index("{"):])
    assert proc.returncode == 0, payload.get("metrics")
    return payload


@pytest.mark.render
@pytest.mark.parametrize("name", ["exponent_texture_albedo_rim", "envmap"])
def test_eevee_sample_material_matches_the_model(tmp_path, name):
    """Checker base, normal map, exponent texture (and the envmap cube) in EEVEE: the material's
    exact 4-tap bilinear makes the GPU's filtering irrelevant (nodes/sampling.py)."""
    payload = _eevee_compare(SAMPLES / f"{name}.vmt", tmp_path / "e.exr")
    assert payload["metrics"]["max_all"] <= 2.0 and payload["metrics"]["pixels"] > 200


@pytest.mark.render
def test_render_folder_writes_a_contact_sheet_and_summary(tmp_path):
    proc = _cli(["render", str(SAMPLES), "--resolution", "24", "--out", str(tmp_path), "--json"], 240)
    payload = json.loads(proc.stdout[proc.stdout.index("{"):])
    assert not payload["failed"], payload["failed"]
    assert len(payload["materials"]) == len(list(SAMPLES.rglob("*.vmt")))
    assert Path(payload["contact_sheet"]).stat().st_size > 500
    over = sorted(Path(e["material"]).stem for e in payload["materials"] if not e["passes"])
    assert over == [], over  # every sample, the envmap included, is within 2/255 in Cycles
    assert [e["tile"] for e in payload["materials"][:2]] == [[0, 0], [0, 1]]  # row, column on the sheet
    assert proc.returncode == 0
    text = _cli(["render", str(SAMPLES / "derived"), "--resolution", "16", "--out", str(tmp_path / "d")], 120)
    assert text.returncode == 0 and "tile 1 (row 0, col 0)" in text.stdout, text.stdout


@pytest.mark.render
@pytest.mark.slow
@pytest.mark.parametrize("vmt", sorted(str(p.relative_to(SAMPLES)) for p in SAMPLES.rglob("*.vmt")))
def test_eevee_every_sample_matches_the_model(tmp_path, vmt):
    payload = _eevee_compare(SAMPLES / vmt, tmp_path / "e.exr")
    assert payload["metrics"]["max_all"] <= 2.0, payload.get("metrics")


_EEVEE_SCRIPT = """
import json, sys
sys.path.insert(0, {tests!r})
from harness.test_render import textured_material
from source_phong_addon.harness.compare import compare_render
from source_phong_addon.harness.render import render_material
m, tex = textured_material()
r = render_material(m, tex, engine="eevee", resolution=32, out={out!r})
metrics = compare_render(m, tex, r.exr, r.json)
print("METRICS" + json.dumps(metrics.as_dict()))
"""


@pytest.mark.render
def test_eevee_textured_material_matches_the_model(tmp_path):
    """EEVEE (subprocess, timeout) on smooth textures, all three light kinds, rim: within 2/255."""
    script = _EEVEE_SCRIPT.format(tests=str(REPO / "tests"), out=str(tmp_path / "e.exr"))
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, "-c", script], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=EEVEE_TIMEOUT)
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("METRICS")]
    assert line, proc.stderr[-2000:]
    metrics = json.loads(line[0][len("METRICS"):])
    assert metrics["pixels"] > 200 and metrics["max_all"] <= 2.0, metrics
