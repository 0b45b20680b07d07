"""UnlitGeneric: its own group, never the lit Phong one.

UnlitGeneric runs the same VertexLitGeneric helper with lighting off: the output is the base
texture (decoded per texel, spec §2.14 / Q5) times M = the gamma table of $color · $color2
(spec §2.8; the $blendtintbybasealpha lerp), lerped toward $selfillumtint x albedo by the
self-illumination mask, alpha base.a · $alpha, written with the same opacity rules as the lit
shader (material.apply_opacity); as core/unlit.py. No ambient cube, lights or specular.
$detail (x $detailtint) is TextureCombine on the base before the albedo and
TextureCombinePostLighting on the albedo before the self-illumination lerp
(vertexlit_and_unlit_generic_ps2x.fxc), modes 0-2 and 5-9 (nodes/detail.py). $envmap adds
ENV_MAP_SCALE x cube(R) x $envmaptint, R = 2 N (N·E) - E (N·N) about the interpolated vertex
normal (CalcReflectionVectorUnnormalized; the cube is sampled in the material, which owns the
atlas image); $envmapcontrast / $envmapsaturation are not resolved fields (core/unlit.py reads
their identity defaults), nor are $envmapmask and $basealphaenvmapmask (core/unlit.py warns).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ...core.params import SourceMaterial
from ...core.texture import Texture
from . import detail as detail_nodes
from .graph import Graph, Value

UNLIT_GROUP = "Source Unlit"
ENVMAP_INPUTS = (("Envmap", "NodeSocketColor", (0.0, 0.0, 0.0, 1.0)),  # cube(R), linear (images.cube_atlas)
                 ("Envmap Tint", "NodeSocketColor", (1.0, 1.0, 1.0, 1.0)), ("Envmap Scale", "NodeSocketFloat", 1.0))
_VERSION = 2


def is_unlit(material: SourceMaterial) -> bool:
    """UnlitGeneric, and the fallback of every shader not modelled (core.resolve.shader_model)."""
    from ...core.resolve import shader_model

    return shader_model(material.shader.lower()) == "unlitgeneric"


def _features(m: SourceMaterial, has_mask: bool) -> tuple[bool, bool, str]:
    """(alpha, blend tint, self-illumination "" / "alpha" / "mask"): what the group is built with."""
    from .specialise import uses_alpha

    selfillum = "" if m.selfillum is None else ("mask" if has_mask else "alpha")
    blend_tint = bool(m.blend_tint_by_base_alpha) and m.selfillum is None  # $selfillum wins
    return uses_alpha(m), blend_tint, selfillum


def unlit_group(bpy: Any, alpha: bool, blend_tint: bool = False, selfillum: str = "", detail: int = -1,
                envmap: bool = False) -> Any:
    """Shared per feature set: albedo = base x M (or the $blendtintbybasealpha lerp, spec §2.8),
    lerped toward $selfillumtint x albedo by the mask ($selfillummask rgb or base alpha), no
    lighting; alpha = M.a x base.a (M.a alone with self-illumination or blend tint). ``detail``:
    the DETAIL_BLEND_MODE (nodes/detail.py), -1 none; ``envmap``: + cube(R) x tint x scale."""
    name = UNLIT_GROUP + "".join(f" {t}" for f, t in ((alpha, "a"), (blend_tint, "bt"), (selfillum, "si"),
                                                       (selfillum == "mask", "m"), (detail >= 0, f"d{detail}"),
                                                       (envmap, "env")) if f)
    tree = bpy.data.node_groups.get(name)
    if tree is not None and tree.get("source_phong_version") == _VERSION:
        return tree
    if tree is None:
        tree = bpy.data.node_groups.new(name, "ShaderNodeTree")
        inputs = [("Base Color", "NodeSocketColor"), ("Base Alpha", "NodeSocketFloat"),
                  ("Color", "NodeSocketColor"), ("Alpha", "NodeSocketFloat")]
        if blend_tint:
            inputs.append(("Blend Tint Over Base", "NodeSocketFloat"))
        if selfillum:
            inputs.append(("Selfillum Tint", "NodeSocketColor"))
        if selfillum == "mask":
            inputs.append(("Selfillum Mask", "NodeSocketColor"))
        for n, t in inputs:
            item = tree.interface.new_socket(n, in_out="INPUT", socket_type=t)
            item.default_value = (1.0, 1.0, 1.0, 1.0) if t == "NodeSocketColor" else 1.0
        for n, t, default in (detail_nodes.INPUTS if detail >= 0 else ()) + (ENVMAP_INPUTS if envmap else ()):
            tree.interface.new_socket(n, in_out="INPUT", socket_type=t).default_value = default
        if blend_tint:
            tree.interface.items_tree["Blend Tint Over Base"].default_value = 0.0
        tree.interface.new_socket("Color", in_out="OUTPUT", socket_type="NodeSocketColor")
        tree.interface.new_socket("Alpha", in_out="OUTPUT", socket_type="NodeSocketFloat")
    tree.nodes.clear()
    tree["source_phong_version"] = _VERSION
    g = Graph(tree)
    inp, out = g.node("NodeGroupInput"), g.node("NodeGroupOutput")
    base, base_a, M = inp.outputs["Base Color"], inp.outputs["Base Alpha"], inp.outputs["Color"]
    d = (inp.outputs["Detail"], inp.outputs["Detail Alpha"], inp.outputs["Detail Blend Factor"]) if detail >= 0 \
        else None
    if d is not None:
        base, base_a = detail_nodes.combine_rgba(g, detail, base, base_a, *d)  # base.a changes in 8, 9
    if blend_tint:
        albedo = g.vlerp(base, g.vlerp(g.vmul(base, M), M, inp.outputs["Blend Tint Over Base"]), base_a)
    else:
        albedo = g.vmul(base, M)
    color = albedo if d is None else detail_nodes.post_lighting(g, detail, albedo, *d)
    if selfillum:
        lit = g.vmul(inp.outputs["Selfillum Tint"], albedo)
        if selfillum == "mask":  # per RGB channel
            n = g.node("ShaderNodeMix", data_type="VECTOR", factor_mode="NON_UNIFORM", clamp_factor=False)
            g.feed(n.inputs[1], inp.outputs["Selfillum Mask"])
            g.feed(n.inputs[4], color)
            g.feed(n.inputs[5], lit)
            color = n.outputs[1]
        else:
            color = g.vlerp(color, lit, base_a)
    if envmap:  # rgb = Dc + ENV_MAP_SCALE x cube(R) x $envmaptint
        env = g.vmul(g.vscale(inp.outputs["Envmap"], inp.outputs["Envmap Scale"]), inp.outputs["Envmap Tint"])
        color = g.vadd(color, env)
    g.feed(out.inputs["Color"], color)
    a: Value = 1.0
    if alpha:
        a = inp.outputs["Alpha"] if (selfillum or blend_tint) else g.mul(base_a, inp.outputs["Alpha"])
    g.feed(out.inputs["Alpha"], a)
    return tree


def build_unlit_material(material: SourceMaterial, textures: Mapping[str, Texture], *,
                         name: str | None = None, engine: str | None = None) -> Any:
    """A Blender material for an UnlitGeneric ``material`` (emission of base x colour)."""
    import bpy

    from .material import HALF_MAX, _image_lookup, _material_name, apply_opacity, new_material
    mask_tex = textures.get("selfillummask") if material.has("selfillummask") else None
    alpha, blend_tint, selfillum = _features(material, mask_tex is not None)
    detail = detail_nodes.mode(material, material.has("detail") and "detail" in textures, detail_nodes.UNLIT_BUILT)
    mat, g = new_material(name or _material_name(material))
    if hasattr(mat, "cycles") and hasattr(mat.cycles, "emission_sampling"):
        mat.cycles.emission_sampling = "NONE"
    node = g.node("ShaderNodeGroup")
    env_tex = textures.get("envmap") if material.envmap is not None and material.has("envmap") else None
    envmap = env_tex is not None and env_tex.is_cubemap and not env_tex.stand_in
    node.node_tree = unlit_group(bpy, alpha, blend_tint, selfillum, detail, envmap)
    node.name = "Source Phong"  # the one name proxies, panels and the importer look the group node up by
    node.label = "Source Unlit"
    mat["source_phong_group"] = node.node_tree.name
    mat["source_phong_path"] = material.path
    uv = g.node("ShaderNodeUVMap").outputs["UV"]
    base = textures.get("base") if material.has("base") else None
    rgb, a = _image_lookup(g, base, uv, engine == "cycles") if base is not None else ((1.0, 1.0, 1.0), 1.0)
    g.feed(node.inputs["Base Color"], rgb)
    g.feed(node.inputs["Base Alpha"], a)
    node.inputs["Color"].default_value = (*material.color, 1.0)
    node.inputs["Alpha"].default_value = min(max(float(material.alpha), 0.0), 1.0)
    if blend_tint:
        node.inputs["Blend Tint Over Base"].default_value = float(material.blend_tint_color_over_base)
    if selfillum:
        node.inputs["Selfillum Tint"].default_value = (*material.selfillum.tint, 1.0)
    if selfillum == "mask":
        g.feed(node.inputs["Selfillum Mask"], _image_lookup(g, mask_tex, uv, engine == "cycles")[0])  # raw rgb
    if detail >= 0:  # detailColor.rgb *= g_DetailTint (vertexlit_and_unlit_generic_ps2x.fxc)
        detail_nodes.feed(g, node, material, dict(textures), uv, engine == "cycles", tuple(material.detail.tint))
    if envmap:
        _feed_envmap(g, node, material, env_tex)
    emit = g.node("ShaderNodeEmission")
    g.feed(emit.inputs["Color"], g.vmath("MINIMUM", node.outputs["Color"], (HALF_MAX,) * 3))
    shader = apply_opacity(g, mat, material, emit.outputs[0], node.outputs["Alpha"] if alpha else 1.0, engine, base)
    g.links.new(shader, g.node("ShaderNodeOutputMaterial").inputs["Surface"])
    return mat


def _feed_envmap(g: Graph, node: Any, m: SourceMaterial, texture: Texture) -> None:
    """cube(R) of the envmap atlas (sampling.cube, as core.model's cube lookup), R = 2 N (N·V) - V
    with N the interpolated vertex normal and V the unit vector to the eye: the direction of the
    shader's unnormalised 2 N (N·E) - E (N·N), and a cube lookup reads only the direction."""
    from .. import images as images_mod
    from .sampling import cube

    geo = g.node("ShaderNodeNewGeometry")
    N, V = geo.outputs["Normal"], geo.outputs["Incoming"]
    R = g.vmath("SUBTRACT", g.vscale(N, g.mul(g.dot(N, V), 2.0)), V)
    g.feed(node.inputs["Envmap"], cube(g, images_mod.cube_atlas(texture), R))
    assert m.envmap is not None
    node.inputs["Envmap Tint"].default_value = (*m.envmap.tint, 1.0)
    node.inputs["Envmap Scale"].default_value = float(m.envmap.scale)
