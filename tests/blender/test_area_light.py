"""An area light feeds a spot slot as the spot of its far field (core.lights, docs/formats.md §2),
with a warning naming the approximation."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
RIM = REPO / "sample_vmts" / "materials" / "models" / "sample" / "rimlight.vmt"


def test_area_light_binds_as_the_far_field_spot(empty_scene):
    import bpy

    from source_phong_addon.blender.importer import import_vmt
    from source_phong_addon.blender.lights import bound_lights, slot_kinds

    data = bpy.data.lights.new("panel", "AREA")
    data.energy, data.color = 40.0, (1.0, 0.5, 0.25)
    obj = bpy.data.objects.new("panel", data)
    obj.location = (0.0, 0.0, 3.0)
    empty_scene.collection.objects.link(obj)
    bpy.context.view_layer.update()
    result = import_vmt(RIM)
    node = result.material.node_tree.nodes["Source Phong"]
    assert slot_kinds(node) == ["spot"] and bound_lights(node) == [obj]
    assert any("'panel' (area) is approximated by the engine's spot" in w for w in result.warnings)
    mesh = bpy.data.objects.new("o", bpy.data.meshes.new("m"))  # drivers of a used material evaluate
    empty_scene.collection.objects.link(mesh)
    mesh.data.materials.append(result.material)
    bpy.context.view_layer.update()
    bpy.context.view_layer.update()  # drivers evaluate on the update after they were added
    colour = tuple(node.inputs["Light 0 Color"].default_value)[:3]
    # C = P/pi^2 * rgb, as float32 sockets hold it
    assert colour == pytest.approx(tuple(40.0 / math.pi**2 * c for c in (1.0, 0.5, 0.25)), rel=2**-23)
    cone = tuple(node.inputs["Light 0 Cone"].default_value)
    assert cone == pytest.approx((math.cos(math.pi / 2), 1.0, 1.0), abs=2**-24)  # phi = pi, theta = 0, exp 1
    direction = tuple(node.inputs["Light 0 Direction"].default_value)
    assert direction == pytest.approx((0.0, 0.0, -1.0), abs=1e-6)  # its normal: -Z, unrotated


def test_shading_from_lights_given_names_the_area_approximation_too(empty_scene):
    import bpy

    from source_phong_addon.blender.importer import import_vmt

    obj = bpy.data.objects.new("panel", bpy.data.lights.new("panel", "AREA"))
    empty_scene.collection.objects.link(obj)
    point = bpy.data.objects.new("bulb", bpy.data.lights.new("bulb", "POINT"))
    empty_scene.collection.objects.link(point)
    warnings = import_vmt(RIM, lights=[point, obj]).warnings  # as the panel and shading pass them
    assert [w.split(" (")[0] for w in warnings if "approximated" in w] == ["light 'panel'"]
