"""``source-phong reference`` and ``reference()``: an analytic sphere G-buffer built with numpy,
written as EXR + scene JSON, evaluated from the files, read back and checked against the model."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from types import MappingProxyType

import numpy as np
import pytest

from source_phong_addon import cli
from source_phong_addon.core import scene as sc
from source_phong_addon.core.ambient_cube import AmbientCube
from source_phong_addon.core.lights import light_from_blender
from source_phong_addon.core.model import evaluate
from source_phong_addon.core.params import Exponent, Rim, SourceMaterial, TextureSlot
from source_phong_addon.core.reference import reference
from source_phong_addon.core.texture import Texture

SAMPLE = "sample_vmts/materials/models/sample"


def sphere_scene(tmp_path, layout=None, half=False, size=48):
    gb, camera = sc.analytic_sphere(size, size)
    lights = (
        light_from_blender("POINT", (1.0, 0.9, 0.8), 400.0, (2.5, -3.0, 2.0), name="key"),
        light_from_blender("SUN", (0.6, 0.7, 1.0), 1.5, direction=(0.5, 0.3, -0.8), name="fill"),
    )
    cube = AmbientCube(((0.05, 0.05, 0.06), (0.04, 0.04, 0.04), (0.02, 0.02, 0.03), (0.03, 0.03, 0.03),
                        (0.10, 0.10, 0.12), (0.01, 0.01, 0.01)))
    layout = dict(layout or sc.DEFAULT_LAYOUT)
    beauty = np.concatenate([np.zeros(gb.shape + (3,)), gb.coverage[..., None]], axis=-1)
    sc.write_gbuffer(tmp_path / "g.exr", gb, layout, beauty=beauty, half=half)
    scene = sc.Scene(camera=camera, lights=lights, ambient_cube=cube, resolution=(size, size), engine="model",
                     gbuffer=layout, gbuffer_file="g.exr")
    sc.write_scene(scene, tmp_path / "scene.json")
    return gb, scene


def checker_material() -> tuple[SourceMaterial, dict[str, Texture]]:
    slots = {r: TextureSlot(r, f"test/{r}", "sRGB" if r == "base" else "raw") for r in ("base", "exponent")}
    m = SourceMaterial(path="test.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                       exponent=Exponent("texture", 150.0), boost=4.0, fresnel_ranges=(0.2, 0.6, 1.0),
                       rim=Rim(enabled=True, exponent=3.0, boost=2.0), textures=MappingProxyType(slots))
    ij = np.indices((8, 8)).sum(axis=0) % 2
    base = np.stack([0.3 + 0.6 * ij, 0.5 * np.ones((8, 8)), 0.8 - 0.5 * ij, np.ones((8, 8))], axis=-1)
    expo = np.stack([0.1 + 0.8 * ij, 0.5 * np.ones((8, 8)), np.zeros((8, 8)), np.ones((8, 8))], axis=-1)
    tex = {"base": Texture("test/base", "base", "sRGB", base[None].astype(np.float32)),
           "exponent": Texture("test/exponent", "exponent", "raw", expo[None].astype(np.float32))}
    return m, tex


def read_reference(path) -> dict[str, np.ndarray]:
    ch = sc.read_exr(path)
    layers = {}
    for layer, chans in sc.REFERENCE_LAYERS.items():
        layers[layer] = np.stack([ch[f"{layer}.{c}"] for c in chans], axis=-1).astype(np.float64)
    return layers


def test_reference_round_trip_on_an_analytic_sphere(tmp_path):
    gb, scene = sphere_scene(tmp_path)
    m, tex = checker_material()
    summary = reference("test.vmt", tmp_path / "scene.json", None, tmp_path / "ref.exr", material=m, textures=tex)
    expected = evaluate(m, tex, gb, scene.camera.position, list(scene.lights), scene.ambient_cube, terms=True)
    got = read_reference(tmp_path / "ref.exr")
    hit = gb.coverage > 0.5
    assert summary["pixels"] == int(hit.sum()) > 800
    # float32 storage of the G-buffer and of the result: agreement to float32 precision
    assert np.abs(got["Reference"][..., :3] - expected.rgb).max() < 1e-5 * max(1.0, expected.rgb.max())
    assert np.array_equal(got["Reference"][..., 3] > 0, hit)
    for term, layer in sc.TERM_LAYER.items():
        assert np.abs(got[layer] - expected.terms[term]).max() < 1e-5 * max(1.0, np.abs(expected.terms[term]).max())
    assert np.abs(got["Normal"][hit] - gb.normal[hit]).max() < 1e-6
    assert got["Specular"][hit].max() > 0.05 and got["Rim"][hit].max() > 0.0 and got["Diffuse"][hit].min() >= 0
    assert np.all(got["Reference"][~hit] == 0.0)
    # the beauty written here is black: its comparison is the reference itself
    assert summary["beauty_vs_reference"]["max_abs"] == pytest.approx(np.abs(expected.rgb[hit]).max(), rel=1e-5)


def test_reference_from_hilo_half_float_gbuffer_matches_within_1e5(tmp_path):
    layout = dict(sc.DEFAULT_LAYOUT)
    layout["position"] = sc.ChannelSpec.pair("ViewLayer.p_hi", "ViewLayer.p_lo", "RGB")
    layout["normal"] = sc.ChannelSpec.pair("ViewLayer.n_hi", "ViewLayer.n_lo", "RGB")
    layout["uv"] = sc.ChannelSpec.pair("ViewLayer.uv_hi", "ViewLayer.uv_lo", "RG")
    gb, scene = sphere_scene(tmp_path, layout=layout, half=True)
    m, tex = checker_material()
    reference("test.vmt", tmp_path / "scene.json", tmp_path / "g.exr", tmp_path / "ref.exr", material=m, textures=tex)
    expected = evaluate(m, tex, gb, scene.camera.position, list(scene.lights), scene.ambient_cube)
    got = read_reference(tmp_path / "ref.exr")["Reference"][..., :3]
    hit = gb.coverage > 0.5
    # half-float result storage is not used (the reference EXR is float32); the G-buffer error remains
    assert np.abs(got[hit] - expected.rgb[hit]).max() < 1e-3
    assert np.median(np.abs(got[hit] - expected.rgb[hit])) < 1e-5


def test_reference_command_end_to_end_with_a_vmt(tmp_path, capsys):
    sphere_scene(tmp_path)
    vmt = f"{SAMPLE}/alyx_face.vmt"
    code = cli.main(["reference", vmt, "--scene", str(tmp_path / "scene.json"), "--gbuffer", str(tmp_path / "g.exr"),
                     "--out", str(tmp_path / "ref.exr"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0, out
    assert out["pixels"] > 800 and out["lights"] == 2
    assert all(math.isfinite(v) for v in out["reference"]["max"])
    assert out["terms"]["specular"]["max"][0] > 0.0
    layers = read_reference(tmp_path / "ref.exr")
    assert np.isfinite(layers["Reference"]).all() and layers["Reference"][..., :3].max() > 0.0
    # and the same material via read_material + load_textures gives the same numbers in Python
    from source_phong_addon.core.filesystem import GameFileSystem
    from source_phong_addon.core.resolve import read_material
    from source_phong_addon.core.textures import load_textures

    m = read_material(vmt)
    tex, _ = load_textures(m, GameFileSystem.for_vmt(vmt))
    summary = reference(vmt, tmp_path / "scene.json", None, tmp_path / "ref2.exr", material=m, textures=tex)
    assert summary["reference"] == out["reference"]


def test_reference_command_usage_and_failures(tmp_path, capsys):
    sphere_scene(tmp_path, size=8)
    with pytest.raises(SystemExit) as info:
        cli.main(["reference", "nothing.vmt", "--scene", str(tmp_path / "scene.json"), "--out", "x.exr"])
    assert info.value.code == cli.EXIT_USAGE
    capsys.readouterr()
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    code = cli.main(["reference", f"{SAMPLE}/alyx_face.vmt", "--scene", str(bad), "--out", str(tmp_path / "r.exr"),
                     "--json"])
    assert code == cli.EXIT_FAILED
    assert "format: expected 'source-phong-scene/1'" in json.loads(capsys.readouterr().out)["error"]


def test_reference_rejects_a_gbuffer_missing_a_layer(tmp_path):
    gb, scene = sphere_scene(tmp_path, size=8)
    sc.write_exr(tmp_path / "g.exr", {"ViewLayer.Position.X": np.zeros((8, 8))})
    m, tex = checker_material()
    with pytest.raises(ValueError, match="channel 'ViewLayer.Position.Y'"):
        reference("test.vmt", tmp_path / "scene.json", None, tmp_path / "ref.exr", material=replace(m), textures=tex)
