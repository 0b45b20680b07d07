"""Lights follow the scene without a rebuild: add / delete / hide / type change re-point the
group's light slots (drivers), a gone light goes dark; >4 lights and area lights are reported."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
RIM = REPO / "sample_vmts" / "materials" / "models" / "sample" / "rimlight.vmt"


def _light(bpy, scene, name, kind="POINT", energy=100.0, location=(0, 0, 3)):
    obj = bpy.data.objects.new(name, bpy.data.lights.new(name, kind))
    obj.data.energy = energy
    obj.location = location
    scene.collection.objects.link(obj)
    return obj


def _colour(node, slot):
    return tuple(node.inputs[f"Light {slot} Color"].default_value)[:3]


def test_add_delete_hide_and_type_change_rebind_without_rebuild(addon, empty_scene):
    bpy = addon
    from source_phong_addon.blender.importer import import_vmt
    from source_phong_addon.blender.lights import bound_lights, colour_scale

    a, b = _light(bpy, empty_scene, "a"), _light(bpy, empty_scene, "b", energy=50.0)
    obj = bpy.data.objects.new("o", bpy.data.meshes.new("m"))
    empty_scene.collection.objects.link(obj)
    result = import_vmt(RIM)
    mat = result.material
    obj.data.materials.append(mat)
    node = mat.node_tree.nodes["Source Phong"]
    group, node_ptr = node.node_tree.name, node.as_pointer()
    update = bpy.context.view_layer.update
    update()
    # the panel shows the bound lights
    assert [mat.source_phong.light_0, mat.source_phong.light_1] == [a, b] == bound_lights(node)
    assert _colour(node, 1)[0] == pytest.approx(50.0 * colour_scale("POINT"), rel=1e-5)

    bpy.data.objects.remove(b)  # delete: slot 1 goes dark (not its last colour)
    update()
    assert bound_lights(node) == [a, None] and _colour(node, 1) == (0.0, 0.0, 0.0)
    assert mat.source_phong.light_1 is None
    c = _light(bpy, empty_scene, "c", energy=30.0)  # add: takes the free point slot
    update()
    update()  # drivers evaluate on the update after they were added
    assert bound_lights(node) == [a, c] and mat.source_phong.light_1 == c
    assert _colour(node, 1)[0] == pytest.approx(30.0 * colour_scale("POINT"), rel=1e-5)
    c.hide_render = True  # hide: dark again
    update()
    assert bound_lights(node) == [a, None] and _colour(node, 1) == (0.0, 0.0, 0.0)
    a.data.type = "SPOT"  # type change: a point slot cannot shade a spot without a rebuild
    update()
    assert bound_lights(node) == [None, None]
    assert "'a' (spot) has no free spot slot" in mat["source_phong_light_notes"]
    # never rebuilt: the same node and group
    assert node.as_pointer() == node_ptr and mat.node_tree.nodes["Source Phong"].node_tree.name == group


def test_more_than_four_and_area_lights_are_reported(addon, empty_scene):
    bpy = addon
    from source_phong_addon.blender.importer import import_vmt

    lights = [_light(bpy, empty_scene, f"p{i}", energy=100.0, location=(0, 0, 1 + i)) for i in range(5)]
    _light(bpy, empty_scene, "panel", "AREA", location=(0, 0, 12))  # the weakest at the origin
    bpy.context.view_layer.update()
    result = import_vmt(RIM)
    node = result.material.node_tree.nodes["Source Phong"]
    assert {f"Light {i} Color" for i in range(4)} <= {s.name for s in node.inputs}
    assert "Light 4 Color" not in node.inputs
    text = "\n".join(result.warnings)
    assert "'p4' is left out: the engine feeds at most 4 lights" in text  # the farthest, weakest one
    assert "'panel' is left out: the engine feeds at most 4 lights" in text
    assert [result.material.source_phong.light_0, result.material.source_phong.light_3] == [lights[0], lights[3]]
