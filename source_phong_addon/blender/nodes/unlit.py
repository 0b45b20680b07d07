"""UnlitGeneric: its own group, never the lit Phong one.

UnlitGeneric runs the same VertexLitGeneric helper with lighting off: the output is the base
texture (decoded per texel, spec §2.14 / Q5) times M = the gamma table of $color · $color2
(spec §2.8), alpha base.a · $alpha, written with the same opacity rules as the lit shader
(material.apply_opacity). No ambient cube, lights, specular or self-illumination. $detail and
$envmap of UnlitGeneric are not built here (the material warns through ``unsupported``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ...core.params import SourceMaterial
from ...core.texture import Texture
from .graph import Graph, Value

UNLIT_GROUP = "Source Unlit"
_VERSION = 1


def is_unlit(material: SourceMaterial) -> bool:
    return material.shader.lower() == "unlitgeneric"


def unlit_group(bpy: Any, alpha: bool) -> Any:
    """Shared: Base Color, Base Alpha, Color, Alpha -> Color = base x M, Alpha = base.a x M.a (or 1,
    opaque: the group of an opaque material has no alpha inputs)."""
    name = f"{UNLIT_GROUP}{' a' if alpha else ''}"
    tree = bpy.data.node_groups.get(name)
    if tree is not None and tree.get("source_phong_version") == _VERSION:
        return tree
    if tree is None:
        tree = bpy.data.node_groups.new(name, "ShaderNodeTree")
        tree.interface.new_socket("Base Color", in_out="INPUT", socket_type="NodeSocketColor")
        if alpha:
            tree.interface.new_socket("Base Alpha", in_out="INPUT", socket_type="NodeSocketFloat")
        tree.interface.new_socket("Color", in_out="INPUT", socket_type="NodeSocketColor")
        if alpha:
            tree.interface.new_socket("Alpha", in_out="INPUT", socket_type="NodeSocketFloat")
        tree.interface.new_socket("Color", in_out="OUTPUT", socket_type="NodeSocketColor")
        tree.interface.new_socket("Alpha", in_out="OUTPUT", socket_type="NodeSocketFloat")
        for item in tree.interface.items_tree:
            if item.in_out == "INPUT" and item.socket_type == "NodeSocketColor":
                item.default_value = (1.0, 1.0, 1.0, 1.0)
            elif item.in_out == "INPUT":
                item.default_value = 1.0
    tree.nodes.clear()
    tree["source_phong_version"] = _VERSION
    g = Graph(tree)
    inp, out = g.node("NodeGroupInput"), g.node("NodeGroupOutput")
    g.feed(out.inputs["Color"], g.vmul(inp.outputs["Base Color"], inp.outputs["Color"]))
    a: Value = g.mul(inp.outputs["Base Alpha"], inp.outputs["Alpha"]) if alpha else 1.0
    g.feed(out.inputs["Alpha"], a)
    return tree


def build_unlit_material(material: SourceMaterial, textures: Mapping[str, Texture], *, gbuffer: bool = False,
                         name: str | None = None, engine: str | None = None) -> Any:
    """A Blender material for an UnlitGeneric ``material`` (emission of base x colour)."""
    import bpy

    from .material import HALF_MAX, _image_lookup, _material_name, add_gbuffer_aovs, apply_opacity, new_material
    from .specialise import uses_alpha

    alpha = uses_alpha(material)
    mat, g = new_material(name or _material_name(material))
    if hasattr(mat, "cycles") and hasattr(mat.cycles, "emission_sampling"):
        mat.cycles.emission_sampling = "NONE"
    node = g.node("ShaderNodeGroup")
    node.node_tree = unlit_group(bpy, alpha)
    node.name = "Source Phong"  # the one name proxies, panels and the importer look the group node up by
    node.label = "Source Unlit"
    mat["source_phong_group"] = node.node_tree.name
    mat["source_phong_path"] = material.path
    uv = g.node("ShaderNodeUVMap").outputs["UV"]
    base = textures.get("base") if material.has("base") else None
    rgb, a = _image_lookup(g, base, uv, engine == "cycles") if base is not None else ((1.0, 1.0, 1.0), 1.0)
    g.feed(node.inputs["Base Color"], rgb)
    node.inputs["Color"].default_value = (*material.color, 1.0)
    if alpha:
        g.feed(node.inputs["Base Alpha"], a)
        node.inputs["Alpha"].default_value = min(max(float(material.alpha), 0.0), 1.0)
    emit = g.node("ShaderNodeEmission")
    g.feed(emit.inputs["Color"], g.vmath("MINIMUM", node.outputs["Color"], (HALF_MAX,) * 3))
    shader = apply_opacity(g, mat, material, emit.outputs[0], node.outputs["Alpha"] if alpha else 1.0, engine, base)
    g.links.new(shader, g.node("ShaderNodeOutputMaterial").inputs["Surface"])
    if gbuffer:
        add_gbuffer_aovs(g, g.node("ShaderNodeNewGeometry").outputs["Normal"], uv)
    return mat
