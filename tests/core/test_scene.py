"""The scene JSON and the multi-layer G-buffer EXR (core/scene.py, docs/formats.md)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from source_phong_addon.core import scene as sc
from source_phong_addon.core.ambient_cube import AmbientCube
from source_phong_addon.core.lights import light_from_blender
from source_phong_addon.core.scene import ChannelSpec


def example_scene() -> sc.Scene:
    lights = (
        light_from_blender("POINT", (1.0, 0.9, 0.8), 500.0, (2.0, -3.0, 2.0), name="key"),
        light_from_blender("SPOT", (0.5, 0.5, 1.0), 250.0, (-2.0, -2.0, 3.0), (0.4, 0.4, -0.8),
                           spot_size=0.9, spot_blend=0.2, name="rim"),
        light_from_blender("SUN", (1.0, 1.0, 1.0), 2.0, direction=(0.0, 0.0, -1.0), name="sun"),
    )
    layout = dict(sc.DEFAULT_LAYOUT)
    layout["position"] = ChannelSpec.pair("ViewLayer.sp_pos_hi", "ViewLayer.sp_pos_lo", "RGB")
    cube = AmbientCube(((0.1, 0.1, 0.1), (0.2, 0.2, 0.2), (0.3, 0.0, 0.0), (0.0, 0.3, 0.0), (0.5, 0.5, 0.6),
                        (0.05, 0.04, 0.03)))
    return sc.Scene(camera=sc.Camera((0.0, -4.0, 0.0), (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)), lights=lights,
                    ambient_cube=cube, material="materials/models/sample/alyx_face.vmt", roots=("../corpus",),
                    profile="sdk2013-sp", resolution=(64, 48), engine="CYCLES", gbuffer=layout, gbuffer_file="g.exr")


def test_scene_round_trips_through_json(tmp_path):
    scene = example_scene()
    path = tmp_path / "scene.json"
    sc.write_scene(scene, path)
    back = sc.read_scene(path)
    assert back.lights == scene.lights and back.lights[0].blender["energy"] == 500.0
    assert back.camera == scene.camera and back.ambient_cube == scene.ambient_cube
    assert dict(back.gbuffer) == dict(scene.gbuffer)
    assert (back.material, back.roots, back.profile, back.resolution, back.engine, back.gbuffer_file) == \
        (scene.material, scene.roots, scene.profile, scene.resolution, scene.engine, scene.gbuffer_file)
    data = json.loads(path.read_text())
    assert data["format"] == "source-phong-scene/1"
    assert data["gbuffer"]["layers"]["position"] == {"hi": ["ViewLayer.sp_pos_hi.R", "ViewLayer.sp_pos_hi.G",
                                                            "ViewLayer.sp_pos_hi.B"],
                                                     "lo": ["ViewLayer.sp_pos_lo.R", "ViewLayer.sp_pos_lo.G",
                                                            "ViewLayer.sp_pos_lo.B"]}
    assert sc.resolve_roots(back, path) == [tmp_path / "../corpus"]


@pytest.mark.parametrize(("mutate", "message"), [
    (lambda d: d.update(format="other/1"), "format: expected 'source-phong-scene/1'"),
    (lambda d: d.update(extra=1), "unknown keys \\['extra'\\]"),
    (lambda d: d["lights"].extend(d["lights"][:2]), "at most 4"),
    (lambda d: d["lights"][1].update(color=[1, 2]), "lights\\[1\\]: light 'rim': color must be 3 finite numbers"),
    (lambda d: d.update(ambient_cube=[[0, 0, 0]] * 5), "ambient_cube: expected 6 colours"),
    (lambda d: d["camera"].update(projection="fisheye"), "camera.projection"),
    (lambda d: d["camera"].pop("position"), "camera: expected an object with a position"),
    (lambda d: d["gbuffer"]["layers"].update(uv={"channels": ["a.R"]}), "gbuffer.layers.uv: expected 2 channels"),
    (lambda d: d["gbuffer"]["layers"].update(albedo={"channels": ["a.R"]}), "gbuffer.layers.albedo: unknown layer"),
    (lambda d: d["gbuffer"]["layers"].update(uv={"hi": ["a.R", "a.G"], "lo": ["b.R"]}), "hi/lo pair"),
    (lambda d: d.update(resolution=[64]), "resolution"),
])
def test_scene_errors_name_the_file_and_key(tmp_path, mutate, message):
    data = sc.scene_to_dict(example_scene())
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=message) as info:
        sc.read_scene(path)
    assert str(path) in str(info.value)


def test_scene_json_syntax_error_has_line_and_column(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{\n  "format": "source-phong-scene/1",\n  "camera": {,}\n}\n')
    with pytest.raises(ValueError, match=r"broken.json:3:14: not valid JSON"):
        sc.read_scene(path)


def test_exr_multi_part_round_trip_by_name(tmp_path):
    rng = np.random.default_rng(1)
    channels = {f"ViewLayer.{layer}.{c}": rng.normal(size=(5, 7)).astype(np.float32)
                for layer, cs in (("Position", "XYZ"), ("sp_uv", "RG"), ("Combined", "RGBA")) for c in cs}
    path = tmp_path / "m.exr"
    sc.write_exr(path, dict(reversed(list(channels.items()))))  # part order must not matter
    back = sc.read_exr(path)
    assert set(back) == set(channels)
    for name, values in channels.items():
        assert np.array_equal(back[name], values), name
    # one part per layer, as Blender writes them
    from source_phong_addon.core.oiio import openimageio

    inp = openimageio().ImageInput.open(str(path))
    parts = []
    while inp.seek_subimage(len(parts), 0):
        parts.append(inp.spec().getattribute("oiio:subimagename"))
    inp.close()
    assert sorted(parts) == ["ViewLayer.Combined", "ViewLayer.Position", "ViewLayer.sp_uv"]


def test_hilo_pairs_survive_half_float_storage(tmp_path):
    # EEVEE stores AOVs as half floats (~1e-3 relative); hi + lo/256 brings that to ~1e-6 absolute
    gb, _ = sc.analytic_sphere(24, 16)
    layout = dict(sc.DEFAULT_LAYOUT)
    layout["position"] = ChannelSpec.pair("ViewLayer.p_hi", "ViewLayer.p_lo", "RGB")
    layout["normal"] = ChannelSpec.pair("ViewLayer.n_hi", "ViewLayer.n_lo", "RGB")
    layout.pop("beauty")
    path = tmp_path / "g.exr"
    sc.write_gbuffer(path, gb, layout, half=True)
    back, beauty = sc.read_gbuffer(path, layout)
    assert beauty is None
    assert np.abs(back.position - gb.position).max() < 1e-6
    assert np.abs(back.normal - gb.normal).max() < 1e-6
    assert np.abs(back.uv - gb.uv).max() > 1e-5  # the plain half layer keeps the half-float error
    hi, lo = sc.split_hilo(np.array([1.23456789, -3.3333333]))
    assert hi + lo / 256 == pytest.approx([1.23456789, -3.3333333], abs=1e-15)
    assert np.all(np.abs(lo) <= 0.5)


def test_missing_channel_is_named(tmp_path):
    path = tmp_path / "g.exr"
    sc.write_exr(path, {"ViewLayer.Position.X": np.zeros((2, 2))})
    with pytest.raises(ValueError, match="channel 'ViewLayer.Position.Y' of G-buffer layer 'position' not found"):
        sc.read_gbuffer(path)
    with pytest.raises(ValueError, match="cannot open"):
        sc.read_exr(tmp_path / "nothing.exr")


def test_analytic_sphere_is_exact():
    gb, cam = sc.analytic_sphere(64, 64, radius=1.5, distance=5.0)
    hit = gb.coverage > 0.5
    p, n, s = gb.position[hit], gb.normal[hit], gb.tangent[hit]
    assert np.abs(np.linalg.norm(p, axis=-1) - 1.5).max() < 1e-12
    assert np.abs(n - p / 1.5).max() < 1e-12 and np.abs((n * s).sum(-1)).max() < 1e-12
    up = np.cross(n, s)  # binormal sign +1: toward +v (north)
    assert np.all(up[:, 2] > -1e-12)
    assert np.all((p - cam.position) @ np.array([0.0, 1.0, 0.0]) > 0)  # in front of the camera
    # coverage ≈ the projected disc: half-angle asin(r/d) through a 40° field across 64 px
    half = math.tan(math.asin(1.5 / 5.0)) / math.tan(math.radians(20.0)) * 32
    assert hit.sum() == pytest.approx(math.pi * half * half, rel=0.03)
    assert gb.uv[hit].min() >= 0.0 and gb.uv[hit].max() <= 1.0
