"""Edits persist: re-import and light changes keep edited group inputs, added nodes and their
links; ``reset`` rebuilds from the VMT alone. Every rebuild keeps the material datablock."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
RIM = REPO / "sample_vmts" / "materials" / "models" / "sample" / "rimlight.vmt"


def _edit(mat):
    """An artist's edits: Phong Boost 1 -> 2, a Value node driving Rim Boost, a lone Frame."""
    tree = mat.node_tree
    group = tree.nodes["Source Phong"]
    group.inputs["Phong Boost"].default_value = 2.0
    value = tree.nodes.new("ShaderNodeValue")
    value.name = "my value"
    value.outputs[0].default_value = 0.25
    tree.links.new(value.outputs[0], group.inputs["Rim Boost"])
    tree.nodes.new("NodeFrame").name = "my frame"


def _check_edits(mat):
    tree = mat.node_tree
    group = tree.nodes["Source Phong"]
    assert group.inputs["Phong Boost"].default_value == 2.0
    assert tree.nodes["my value"].outputs[0].default_value == 0.25
    assert group.inputs["Rim Boost"].is_linked
    assert group.inputs["Rim Boost"].links[0].from_node.name == "my value"
    assert "my frame" in tree.nodes
    assert group.inputs["Phong Exponent"].default_value == 30.0  # unedited: the VMT's value


def test_reimport_keeps_edits_and_reset_drops_them(addon, empty_scene):
    from source_phong_addon.blender.importer import import_vmt

    mat = import_vmt(RIM, lights=[]).material
    pointer = mat.as_pointer()
    _edit(mat)
    again = import_vmt(RIM, lights=[]).material
    assert again.as_pointer() == pointer
    _check_edits(again)
    import_vmt(RIM, lights=[])  # and again: the edits are still told apart from the build
    _check_edits(mat)
    import_vmt(RIM, lights=[], reset=True)
    group = mat.node_tree.nodes["Source Phong"]
    assert group.inputs["Phong Boost"].default_value == 1.0 and not group.inputs["Rim Boost"].is_linked
    assert "my value" not in mat.node_tree.nodes and "my frame" not in mat.node_tree.nodes


def test_light_changes_keep_edits(addon, empty_scene):
    bpy = addon
    from source_phong_addon.blender.importer import import_vmt

    mat = import_vmt(RIM, lights=[]).material
    _edit(mat)
    obj = bpy.data.objects.new("o", bpy.data.meshes.new("m"))
    empty_scene.collection.objects.link(obj)
    obj.data.materials.append(mat)
    light = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    empty_scene.collection.objects.link(light)
    with bpy.context.temp_override(material=mat, object=obj):
        assert bpy.ops.material.source_phong_reimport(use_strongest=True) == {"FINISHED"}
    assert "Light 0 Color" in mat.node_tree.nodes["Source Phong"].inputs  # rebuilt with the light
    _check_edits(mat)
    with bpy.context.temp_override(material=mat, object=obj):
        assert bpy.ops.material.source_phong_reimport(reset=True) == {"FINISHED"}
    assert mat.node_tree.nodes["Source Phong"].inputs["Phong Boost"].default_value == 1.0
