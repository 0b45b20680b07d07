"""Canonical scenes, defined in code: the same mesh, camera, lights and world every time.

All geometry stays within |x| < 8 so the G-buffer's hi/lo split is exact (material.py).
Source worlds are Z-up, as Blender's.

``sphere``: UV sphere, radius 1, 64 × 32 segments, smooth shaded, at the origin; Blender's
    sphere UVs (u around, v up) and tangents from that UV map. Perspective camera (50 mm,
    36 mm sensor) at (0, -4.5, 1.2) looking at the origin.
``plane``: 2 × 2 quad in the XY plane (normal +Z), subdivided 16 × 16, UV 0..1 over it;
    camera at (0, -3.2, 2.4) looking at the origin, so N·V runs from ~0.35 to ~0.75.

Lights (engine units via core.lights.light_from_blender): a warm point light (500 W) at
(2.5, -3, 3), a cool sun (strength 1.5) from the upper left, and a spot (300 W, 60°, blend 0.3)
from the right aimed at the origin. Ambient cube: six distinct dim colours (below); the world
background is their mean, for Blender-lit mode.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ..blender.mesh_frame import write_engine_frame
from ..core.ambient_cube import AmbientCube

SCENES = ("sphere", "plane")

AMBIENT = AmbientCube(
    (
        (0.10, 0.06, 0.04),  # +X
        (0.03, 0.05, 0.10),  # -X
        (0.05, 0.08, 0.05),  # +Y
        (0.06, 0.05, 0.07),  # -Y
        (0.12, 0.12, 0.14),  # +Z (sky)
        (0.04, 0.03, 0.02),  # -Z (ground)
    )
)

# name, Blender type, colour, energy, location, point-at target (None: Euler given), extras
LIGHTS = (
    ("key_point", "POINT", (1.0, 0.9, 0.8), 500.0, (2.5, -3.0, 3.0), None, {}),
    ("fill_sun", "SUN", (0.7, 0.8, 1.0), 1.5, (-3.0, -2.0, 4.0), (0.0, 0.0, 0.0), {}),
    ("rim_spot", "SPOT", (1.0, 1.0, 1.0), 300.0, (3.5, 1.5, 1.0), (0.0, 0.0, 0.0),
     {"spot_size": math.radians(60.0), "spot_blend": 0.3}),
)


@dataclass
class CanonicalScene:
    name: str
    scene: Any
    obj: Any
    camera: Any
    lights: list[Any]
    ambient: AmbientCube


def build_scene(name: str, scene: Any | None = None, n_lights: int = 3) -> CanonicalScene:
    """Build canonical scene ``name`` into ``scene`` (default: the context scene)."""
    import bpy

    if name not in SCENES:
        raise ValueError(f"unknown scene {name!r}: expected one of {', '.join(SCENES)}")
    scene = scene or bpy.context.scene
    obj = _sphere(scene) if name == "sphere" else _plane(scene)
    cam_loc = (0.0, -4.5, 1.2) if name == "sphere" else (0.0, -3.2, 2.4)
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    camera.data.lens = 50.0
    camera.data.sensor_width = 36.0
    camera.location = cam_loc
    _look_at(camera, (0.0, 0.0, 0.0))
    scene.collection.objects.link(camera)
    scene.camera = camera
    lights = []
    for lname, kind, colour, energy, loc, target, extra in LIGHTS[:n_lights]:
        data = bpy.data.lights.new(lname, kind)
        data.color = colour
        data.energy = energy
        if hasattr(data, "shadow_soft_size"):
            data.shadow_soft_size = 0.0
        for key, value in extra.items():
            setattr(data, key, value)
        ob = bpy.data.objects.new(lname, data)
        ob.location = loc
        if target is not None:
            _look_at(ob, target)
        scene.collection.objects.link(ob)
        lights.append(ob)
    world = scene.world or bpy.data.worlds.new("world")
    scene.world = world
    set_world(scene, tuple(sum(c[i] for c in AMBIENT.colors) / 6.0 for i in range(3)))
    bpy.context.view_layer.update()
    return CanonicalScene(name, scene, obj, camera, lights, AMBIENT)


def set_world(scene: Any, rgb: Sequence[float]) -> None:
    """Uniform world radiance ``rgb`` (what Blender-lit sees instead of the ambient cube). From 5.0 a
    world always has a node tree, whose Background colour (default 0.05 grey) overrides
    ``world.color``: set both."""
    world = scene.world
    world.color = tuple(float(c) for c in rgb[:3])
    tree = world.node_tree
    if tree is not None:
        for node in tree.nodes:
            if node.bl_idname == "ShaderNodeBackground":
                node.inputs["Color"].default_value = (*world.color, 1.0)
                node.inputs["Strength"].default_value = 1.0


def _look_at(obj: Any, target: tuple[float, float, float]) -> None:
    from mathutils import Vector

    direction = Vector(target) - Vector(obj.location)
    obj.rotation_mode = "XYZ"
    obj.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler("XYZ")


def _sphere(scene: Any) -> Any:
    import bmesh
    import bpy

    mesh = bpy.data.meshes.new("sphere")
    bm = bmesh.new()
    bm.loops.layers.uv.new("UVMap")  # calc_uvs fills an existing layer
    bmesh.ops.create_uvsphere(bm, u_segments=64, v_segments=32, radius=1.0, calc_uvs=True)
    bm.to_mesh(mesh)
    bm.free()
    return _link_smooth(scene, mesh, "sphere")


def _plane(scene: Any) -> Any:
    import bmesh
    import bpy

    mesh = bpy.data.meshes.new("plane")
    bm = bmesh.new()
    bm.loops.layers.uv.new("UVMap")
    bmesh.ops.create_grid(bm, x_segments=16, y_segments=16, size=1.0, calc_uvs=True)
    bm.to_mesh(mesh)
    bm.free()
    return _link_smooth(scene, mesh, "plane")


def _link_smooth(scene: Any, mesh: Any, name: str) -> Any:
    import bpy

    for poly in mesh.polygons:
        poly.use_smooth = True
    write_engine_frame(mesh, "UVMap")  # the engine's per-vertex frame, for the G-buffer (spec §2.1)
    obj = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(obj)
    return obj
