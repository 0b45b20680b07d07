"""The ambient cube of a textured / HDRI world: the six cosine-weighted integrals of the
environment image, in Blender's equirectangular orientation (checked against a Cycles render)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
RIM = REPO / "sample_vmts" / "materials" / "models" / "sample" / "rimlight.vmt"
W, H = 256, 128
# The midpoint rule over texels errs by O(step^2) on each smooth piece (every kink of
# max(0, d.w) and every edge of the test images lies on a texel boundary): step = pi/128 gives
# about step^2/24 ~ 3e-5 relative; 1e-3 leaves room for float32 texels and summation.
TOL = 1e-3


def _rgb(mask: np.ndarray, value: float = 1.0) -> np.ndarray:
    return np.repeat((mask * value)[..., None], 3, axis=-1).astype(np.float32)


def _grid():
    lat = ((np.arange(H) + 0.5) / H - 0.5) * np.pi
    phi = (0.5 - (np.arange(W) + 0.5) / W) * 2.0 * np.pi
    return np.meshgrid(phi, lat)  # (H, W) each, row 0 at the bottom


def test_uniform_hemisphere_and_half_worlds():
    from source_phong_addon.blender.lights import equirect_ambient

    phi, lat = _grid()
    uniform = equirect_ambient(_rgb(np.ones((H, W)), 0.7), strength=2.0).as_array()
    assert np.allclose(uniform, 1.4, rtol=TOL)  # a uniform world: its radiance on every face
    sky = equirect_ambient(_rgb(lat > 0)).as_array()[:, 0]  # bright above the horizon
    assert np.allclose(sky, [0.5, 0.5, 0.5, 0.5, 1.0, 0.0], atol=TOL)
    east = equirect_ambient(_rgb(np.cos(phi) > 0)).as_array()[:, 0]  # bright towards +X
    assert np.allclose(east, [1.0, 0.0, 0.5, 0.5, 0.5, 0.5], atol=TOL)


def _world(bpy, scene, pixels: np.ndarray, strength: float = 1.0):
    img = bpy.data.images.new("env", W, H, alpha=True, float_buffer=True)
    rgba = np.concatenate([pixels, np.ones((H, W, 1), np.float32)], axis=-1)
    img.pixels.foreach_set(rgba.ravel())
    world = bpy.data.worlds.new("w")
    scene.world = world
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = True
    nodes = world.node_tree.nodes
    bg = next(n for n in nodes if n.bl_idname == "ShaderNodeBackground")
    env = nodes.new("ShaderNodeTexEnvironment")
    env.image = img
    env.interpolation = "Closest"
    world.node_tree.links.new(env.outputs["Color"], bg.inputs["Color"])
    bg.inputs["Strength"].default_value = strength
    return world


def _render_towards(bpy, scene, tmp_path, rotation) -> float:
    cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    scene.collection.objects.link(cam)
    cam.rotation_euler = rotation
    cam.data.angle = math.radians(20)
    scene.camera = cam
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 1
    scene.render.resolution_x = scene.render.resolution_y = 4
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.view_settings.view_transform = "Standard"
    scene.render.filepath = str(tmp_path / "bg.exr")
    bpy.ops.render.render(write_still=True)
    out = bpy.data.images.load(str(tmp_path / "bg.exr"))
    px = np.empty(len(out.pixels), np.float32)
    out.pixels.foreach_get(px)
    bpy.data.objects.remove(cam)
    return float(px.reshape(-1, 4)[:, 0].mean())


@pytest.mark.render
def test_orientation_matches_blender_and_the_import_uses_it(empty_scene, tmp_path):
    import bpy

    from source_phong_addon.blender.importer import import_vmt

    phi, lat = _grid()
    _world(bpy, empty_scene, _rgb(np.cos(phi) > 0), strength=3.0)  # bright towards +X only
    # Cycles sees the bright half looking along +X and the dark half along -X: the same mapping
    # (the level itself goes through the output's colour management; only bright vs black matters)
    assert _render_towards(bpy, empty_scene, tmp_path, (math.pi / 2, 0, -math.pi / 2)) > 1.0
    assert _render_towards(bpy, empty_scene, tmp_path, (math.pi / 2, 0, math.pi / 2)) < 1e-4  # pixel filter leak
    result = import_vmt(RIM, lights=[])
    node = result.material.node_tree.nodes["Source Phong"]
    faces = [node.inputs[f"Ambient {f}"].default_value[0] for f in ("+X", "-X", "+Y", "-Y", "+Z", "-Z")]
    assert np.allclose(faces, [3.0, 0.0, 1.5, 1.5, 1.5, 1.5], atol=3 * TOL)
    assert not [w for w in result.warnings if "world" in w]


def test_an_unsupported_world_texture_is_reported(empty_scene):
    import bpy

    from source_phong_addon.blender.importer import import_vmt

    world = bpy.data.worlds.new("w")
    empty_scene.world = world
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = True
    bg = next(n for n in world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
    grad = world.node_tree.nodes.new("ShaderNodeTexGradient")
    world.node_tree.links.new(grad.outputs["Color"], bg.inputs["Color"])
    result = import_vmt(RIM, lights=[])
    assert any("Gradient Texture" in w and "world colour" in w for w in result.warnings)
