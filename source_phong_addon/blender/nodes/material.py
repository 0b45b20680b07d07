"""SourceMaterial + textures -> a Blender material around a shared "Source Phong" group.

The material owns what is per material: the images and their UV lookups, the tangent-space
normal (from the mesh's UV map), the parameter values on the group node and the light drivers.
The group owns the lighting (group.py). Nothing here writes AOVs: the render harness adds its
own (harness/render.py: add_frame_aovs), from the mesh, never from the group's outputs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ...core.ambient_cube import AmbientCube
from ...core.params import SourceMaterial
from ...core.texture import Texture
from .. import images as images_mod
from . import detail as detail_nodes
from .graph import Graph, Value, is_const
from .group import build_group
from .sampling import bilinear
from .specialise import Specialisation, alpha_blends, alpha_test_reference, specialise

# a normal-map texel within this of (0.5, 0.5, 0.5) decodes to no direction (core.model.ZERO_LENGTH / 2)
ZERO_TEXEL = 0.5e-12
HALF_MAX = 65504.0  # the largest float16: EEVEE's render buffers
FLAT_TEXEL = (0.5, 0.5, 1.0)  # the tangent-space vector (0, 0, 1): the interpolated vertex normal
FLAT_BUMP_TEXEL = (127.0 / 255.0, 127.0 / 255.0, 1.0)  # TEXTURE_NORMALMAP_FLAT (spec §1.1), alpha 1


def exponent_constant(m: SourceMaterial) -> float:
    """k when it is one value for the whole material (spec §2.5)."""
    e = m.exponent
    if m.fastpath:
        return max(e.value, 0.0)
    if e.source == "factor" or e.factor != 0.0:
        return 1.0 + e.factor  # no exponent texture: white stand-in, e.r = 1
    if e.source == "texture":
        return 150.0 if not (e.value == e.value) else float(e.value)  # nan -> white stand-in: 150
    return float(e.value)


def build_material(
    material: SourceMaterial,
    textures: Mapping[str, Texture],
    *,
    lights: Sequence[Any] = (),
    light_kinds: Sequence[str] | None = None,
    ambient: AmbientCube | None = None,
    uber: bool = False,
    name: str | None = None,
    engine: str | None = None,
    engine_frame: bool = False,
) -> Any:
    """A new Blender material in Source-exact mode.

    ``lights``: Blender light objects bound by drivers to the light slots (at most 4);
    ``light_kinds`` instead gives slot kinds without binding (e.g. for snapshots).
    ``ambient``: the 6-colour ambient cube (default black). ``uber`` uses the full group (for
    comparison). ``engine="cycles"`` builds for Cycles on the CPU, whose own Linear filtering is
    the model's float bilinear (texel centres, REPEAT/EXTEND), so the raw (bump/exponent/mask)
    lookups are one image node each instead of the 4-tap bilinear (sampling.py) that EEVEE
    needs (sRGB textures keep the 4 taps: Cycles would decode after filtering, spec Q5); None
    (default) or "eevee" builds the exact 4-tap lookups, right in every engine and device.
    ``engine_frame``: apply the normal map in the engine's per-vertex frame, read from the mesh's
    corner attributes (blender/mesh_frame.py: write_engine_frame; spec §2.1, §2.2), falling back
    per mesh to Blender's Normal Map node where the mesh has none of them.
    """
    from .unlit import build_unlit_material, is_unlit

    if is_unlit(material):  # its own terms (unlit.py), never the lit Phong group
        return build_unlit_material(material, textures, name=name, engine=engine)
    kinds = list(light_kinds) if light_kinds is not None else [_kind(o) for o in lights]
    tex = {role: t for role, t in textures.items() if material.has(role) or role in ("base", "bump")}
    spec, group = _specialised_group(material, tex, kinds, uber)
    mat, g = new_material(name or _material_name(material))
    if hasattr(mat, "cycles") and hasattr(mat.cycles, "emission_sampling"):
        mat.cycles.emission_sampling = "NONE"  # the emission is the shaded surface, not a light source
    node = g.node("ShaderNodeGroup")
    node.node_tree = group
    node.name = "Source Phong"
    mat["source_phong_group"] = group.name
    mat["source_phong_path"] = material.path
    mat["source_phong_frame"] = "engine" if engine_frame else "normal-map"
    uv = g.node("ShaderNodeUVMap").outputs["UV"]
    _feed_surface(g, node, material, spec, tex, uv, native=engine == "cycles", engine_frame=engine_frame)
    _bind_lighting(node, ambient, lights)
    _write_output(g, mat, node, material, spec, engine, tex.get("base"))
    return mat


def _specialised_group(material: SourceMaterial, tex: Mapping[str, Texture], kinds: Sequence[str],
                       uber: bool) -> tuple[Specialisation, Any]:
    """The group's own images (light and phong warps with their clamp flags, spec §2.4, §2.7;
    the envmap atlas, spec §2.11), the specialisation they and the material select, its group."""
    import bpy

    group_images: dict[str, tuple[Any, bool, bool]] = {}
    for role in ("lightwarp", "phongwarp"):
        if role in tex and material.has(role):
            t = tex[role]
            group_images[role] = (images_mod.texture_image(t), bool(t.clamp_s), bool(t.clamp_t))
    env_tex = tex.get("envmap")
    if material.envmap is not None and env_tex is not None and env_tex.is_cubemap and not env_tex.stand_in:
        group_images["envmap"] = (images_mod.cube_atlas(env_tex), True, True)  # faces clamp (sampling.cube)
    spec = specialise(
        material, list(kinds), images={r: im[0].name for r, im in group_images.items()}, uber=uber,
        roles=frozenset(tex), clamps={r: (im[1], im[2]) for r, im in group_images.items()},
    )
    return spec, build_group(spec, bpy, group_images)


def _feed_surface(g: Graph, node: Any, material: SourceMaterial, spec: Specialisation,
                  tex: Mapping[str, Texture], uv: Any, native: bool, engine_frame: bool = False) -> Any:
    """spec §7 steps 1-2: the texture lookups, the shading normal, base, Phong mask, exponent map,
    self-illumination mask, detail and envmap mask on the group's inputs, and the parameter
    values; returns the shading normal."""
    needed = {"base": True, "bump": not (material.fastpath or material.basemap_alpha_phong_mask)
              or material.mask_source == "bump_alpha", "exponent": spec.exponent_map,
              "selfillummask": spec.selfillum == "mask"}
    sampled = {role: _image_lookup(g, tex[role], uv, native) for role in needed
               if role in tex and needed[role]}
    base_rgb, base_a = sampled.get("base", ((1.0, 1.0, 1.0), 1.0))  # linear: decoded per texel
    bump_rgb, bump_a = sampled.get("bump", (None, 1.0))

    normal = _shading_normal(g, material, bump_rgb, engine_frame)
    g.feed(node.inputs["Normal"], normal)
    inputs = node.inputs
    if spec.base:
        g.feed(inputs["Base Color"], base_rgb)
        g.feed(inputs["Base Alpha"], base_a)
    mask: Value = base_a if material.mask_source == "base_alpha" else bump_a
    if spec.mask == "input":
        g.feed(inputs["Phong Mask"], mask)
    if spec.exponent_map:
        e_rgb, e_a = sampled.get("exponent", ((1.0, 1.0, 1.0), 1.0))
        g.feed(inputs["Exponent Map"], e_rgb)
        g.feed(inputs["Exponent Map Alpha"], e_a)
    _feed_maps(g, node, material, spec, sampled, tex, uv, native)  # selfillum mask, detail
    set_parameters(node, material, spec)
    if spec.envmap:
        g.feed(inputs["Envmap Mask"], _envmap_mask(g, material, spec, mask, base_rgb, base_a))
    return normal


def _envmap_mask(g: Graph, material: SourceMaterial, spec: Specialisation, mask: Value, base_rgb: Value,
                 base_a: Value) -> Value:
    """spec §2.11 the envmap mask: base alpha, or the normal map's alpha ($normalmapalphaenvmapmask;
    1 or its inverse in the SELFILLUMFRESNEL variant), optionally inverted ($invertphongmask)."""
    assert material.envmap is not None
    si_fresnel = material.selfillum is not None and material.selfillum.fresnel
    inv = 1.0 if material.invert_phong_mask else 0.0
    nmae = 1.0 if material.envmap.normalmap_alpha_mask else 0.0
    env_mask = mask
    if spec.luminance_mask and nmae and not si_fresnel:  # spec §6: the mask the envmap reads too
        from .group import luminance

        env_mask = g.lerp(mask, luminance(g, base_rgb), float(material.luminance_phong_mask))
    em = g.lerp(base_a, inv if si_fresnel else env_mask, nmae)  # spec §2.11 (SELFILLUMFRESNEL variant)
    if material.invert_phong_mask:
        em = g.sub(1.0, em)
    return em


def _bind_lighting(node: Any, ambient: AmbientCube | None, lights: Sequence[Any]) -> None:
    """spec §2.4 the ambient cube's six colours and spec §3 the light slots' drivers."""
    if ambient is not None:
        from ..lights import set_ambient

        set_ambient(node, ambient)
    if lights:
        from ..lights import bind_light

        for slot, obj in enumerate(lights):
            bind_light(node, slot, obj)


def _write_output(g: Graph, mat: Any, node: Any, material: SourceMaterial, spec: Specialisation,
                  engine: str | None, base: Texture | None) -> None:
    """spec §2.12 the group's colour as an emission, with the engine's opacity and culling."""
    out = g.node("ShaderNodeOutputMaterial")
    emit = g.node("ShaderNodeEmission")
    # EEVEE's beauty is float16 and saturates at 65504; clamp there so both engines agree
    g.feed(emit.inputs["Color"], g.vmath("MINIMUM", node.outputs["Color"], (HALF_MAX,) * 3))
    emit.inputs["Strength"].default_value = 1.0
    shader = apply_opacity(g, mat, material, emit.outputs[0], node.outputs["Alpha"] if spec.alpha else 1.0, engine,
                           base)
    g.links.new(shader, out.inputs["Surface"])


def _feed_maps(g: Graph, node: Any, m: SourceMaterial, spec: Specialisation, sampled: Mapping[str, Any],
               tex: Mapping[str, Texture], uv: Any, native: bool) -> None:
    """The $selfillummask texel (raw rgb, per channel, spec §2.9) and the $detail lookup at its
    own UV (nodes/detail.py; the skin shader has no $detailtint: skin_dx9_helper.cpp)."""
    if spec.selfillum == "mask":
        g.feed(node.inputs["Selfillum Mask"], sampled["selfillummask"][0])
    if spec.detail >= 0:
        detail_nodes.feed(g, node, m, dict(tex), uv, native)


def apply_opacity(g: Graph, mat: Any, material: SourceMaterial, shader: Any, alpha: Value,
                  engine: str | None = None, base: Texture | None = None) -> Any:
    """The surface shader written the engine's way, and its culling (the rules of core.model's
    output alpha): ``alpha`` is the shader's alpha (spec §2.12), ``base`` the base texture.

    A = ``alpha`` where the framebuffer blends (``specialise.alpha_blends``), else 1; $alphatest
    makes A 0 where ``alpha`` < the reference (D3D's GEQUAL test). $additive adds colour x A to
    what is behind (SRCALPHA, ONE) and hides nothing: Transparent + the scaled shader; otherwise
    the shader is drawn over what is behind with A (opaque when A is 1). EEVEE renders blending
    BLENDED (exact, sorted), the rest DITHERED (exact for A 0/1). Back faces are culled unless
    $nocull: ``use_backface_culling`` for EEVEE; Cycles ignores it, so builds that may render in
    Cycles (engine None or "cycles") make back faces transparent."""
    blends = alpha_blends(material, base)
    coverage: Value = alpha if blends else 1.0
    if material.alpha_test:
        passed = g.sub(1.0, g.math("LESS_THAN", alpha, alpha_test_reference(material)))  # alpha >= ref
        coverage = g.mul(passed, coverage)
    additive = bool(getattr(material, "additive", False))
    opaque = is_const(coverage) and coverage == 1.0
    if additive:
        if not opaque:
            scaled = g.node("ShaderNodeMixShader")  # A x shader: a mix with no shader (black, clear)
            g.feed(scaled.inputs[0], coverage)
            g.links.new(shader, scaled.inputs[2])
            shader = scaled.outputs[0]
        add = g.node("ShaderNodeAddShader")
        g.links.new(g.node("ShaderNodeBsdfTransparent").outputs[0], add.inputs[0])
        g.links.new(shader, add.inputs[1])
        shader = add.outputs[0]
    elif not opaque:
        shader = _mix_transparent(g, coverage, shader, transparent_at=0.0)
    if hasattr(mat, "surface_render_method"):
        method = "BLENDED" if (blends or additive) else "DITHERED"
        if mat.surface_render_method != method:
            mat.surface_render_method = method
    nocull = bool(getattr(material, "nocull", False))
    mat.use_backface_culling = not nocull
    if not nocull and engine != "eevee":
        backfacing = g.node("ShaderNodeNewGeometry").outputs["Backfacing"]
        shader = _mix_transparent(g, backfacing, shader, transparent_at=1.0)
    return shader


def _mix_transparent(g: Graph, factor: Value, shader: Any, transparent_at: float) -> Any:
    """Mix ``shader`` with a Transparent BSDF: transparent where ``factor`` is ``transparent_at``."""
    mix = g.node("ShaderNodeMixShader")
    g.feed(mix.inputs[0], factor)
    transparent = g.node("ShaderNodeBsdfTransparent").outputs[0]
    first, second = (transparent, shader) if transparent_at == 0.0 else (shader, transparent)
    g.links.new(first, mix.inputs[1])
    g.links.new(second, mix.inputs[2])
    return mix.outputs[0]


def new_material(name: str) -> tuple[Any, Graph]:
    """A new material with an empty node tree, and the graph builder on it."""
    import bpy

    mat = bpy.data.materials.new(name)
    if mat.node_tree is None or bpy.app.version < (5, 0, 0):
        mat.use_nodes = True  # deprecated in 5.0, where materials always have a node tree
    mat.node_tree.nodes.clear()
    return mat, Graph(mat.node_tree)


def set_parameters(node: Any, m: SourceMaterial, spec: Specialisation) -> None:
    """Write the material's engine-effective values into the group node's inputs."""
    inputs = node.inputs

    def put(name: str, value: Any) -> None:
        if name in inputs:
            sock = inputs[name]
            if isinstance(value, tuple) and len(sock.default_value) == 4:
                value = (*value[:3], 1.0)
            sock.default_value = value

    put("Color", tuple(m.color))
    put("Alpha", float(m.alpha))
    put("Blend Tint Over Base", float(m.blend_tint_color_over_base))
    # spec §0: without the skin path (e.g. $phong without $bumpmap) the engine draws no specular
    put("Phong Boost", float(m.boost) if m.phong else 0.0)
    put("Luminance Phong Mask", float(m.luminance_phong_mask))
    put("Phong Exponent", exponent_constant(m))
    put("Phong Exponent Factor", float(m.exponent.factor))
    put("Fresnel Ranges", tuple(m.fresnel_ranges))
    put("Fresnel", float(m.fresnel_ranges[1]))
    if m.tint is not None:
        put("Phong Tint", tuple(m.tint))
    put("Rim Exponent", float(m.rim.exponent))
    put("Rim Boost", float(m.rim.boost))
    put("Rim Mask", float(m.rim.mask))
    if m.envmap is not None:
        put("Envmap Tint", tuple(m.envmap.tint))
        put("Envmap Fresnel", float(m.envmap.fresnel))
        put("Envmap Scale", float(m.envmap.scale))
    if m.selfillum is not None:
        put("Selfillum Tint", tuple(m.selfillum.tint))
        lo, hi, exponent = (float(v) for v in m.selfillum.fresnel_min_max_exp)
        bias = lo / hi if hi != 0.0 else 0.0  # spec §2.9 (C++ l.755-768)
        put("Selfillum Fresnel", (bias, 1.0 - bias, exponent))
        put("Selfillum Brightness", hi)


def _image_lookup(g: Graph, texture: Texture, uv: Any, native: bool = False) -> tuple[Any, Any]:
    """Exact bilinear (sampling.py) of the texture's image at the mesh UV; ``native``: Cycles' own
    Linear lookup where it is the same filter (CPU float bilinear, one extension for both axes)."""
    image = images_mod.texture_image(texture)
    exact = not (native and texture.clamp_s == texture.clamp_t)
    return bilinear(g, image, uv, clamp_s=texture.clamp_s, clamp_t=texture.clamp_t, exact=exact,
                    srgb=texture.colour_space == "sRGB")  # decoded per texel (spec Q5)


def _shading_normal(g: Graph, m: SourceMaterial, bump_rgb: Any, engine_frame: bool = False) -> Any:
    """spec §2.2: bump-mapped N, or the interpolated vertex normal (bamask, fastpath, no skin path).

    The skin path without $bumpmap binds the flat normal texture (127, 127, 255) (spec §1.1, §7
    step 2), whose decoded tangent-space normal (-1/255, -1/255, 1) is tilted by ~0.32° from the
    vertex normal: that constant texel goes through the same tangent-space lookup as a bump map.
    The plain VertexLitGeneric path (no skin shader, spec §0) binds no normal map at all.
    ``engine_frame``: the engine's per-vertex frame from the mesh (:func:`_engine_frame_normal`)."""
    if m.fastpath or m.basemap_alpha_phong_mask or (bump_rgb is None and not m.phong):
        return g.node("ShaderNodeNewGeometry").outputs["Normal"]
    if bump_rgb is None:
        bump_rgb = FLAT_BUMP_TEXEL
    # Source normal maps are DirectX-style (green = -V in Blender's UV space): flip green for
    # Blender's OpenGL-style tangent frame (spec §8 Q6).
    # A texel decoding to a zero-length vector (2c - 1 = 0, e.g. a float (0.5, 0.5, 0.5)) has no
    # direction: the engine's normalize gives NaN, EEVEE's Normal Map node 0 (Cycles falls back
    # itself). docs/formats.md §6: use the interpolated vertex normal, i.e. feed the flat texel.
    nmap = g.node("ShaderNodeNormalMap", space="TANGENT")
    if is_const(bump_rgb):  # a 1x1 normal map (folded by sampling.bilinear)
        r, gg, b = bump_rgb[:3]
        if max(abs(r - 0.5), abs(gg - 0.5), abs(b - 0.5)) <= ZERO_TEXEL:
            r, gg, b = FLAT_TEXEL
        g.feed(nmap.inputs["Color"], (r, 1.0 - gg, b))
        return _engine_frame_normal(g, (r, 1.0 - gg, b), nmap) if engine_frame else nmap.outputs["Normal"]
    sep = g.node("ShaderNodeSeparateColor")
    g.links.new(bump_rgb, sep.inputs[0])
    comb = g.node("ShaderNodeCombineColor")
    g.links.new(sep.outputs[0], comb.inputs[0])
    g.feed(comb.inputs[1], g.sub(1.0, sep.outputs[1]))
    g.links.new(sep.outputs[2], comb.inputs[2])
    offset = g.vmath("DISTANCE", comb.outputs[0], (0.5, 0.5, 0.5))
    valid = g.math("GREATER_THAN", offset, ZERO_TEXEL)
    texel = g.node("ShaderNodeMix", data_type="VECTOR", clamp_factor=True)
    g.feed(texel.inputs[0], valid)
    texel.inputs[4].default_value = FLAT_TEXEL
    g.links.new(comb.outputs[0], texel.inputs[5])
    g.links.new(texel.outputs[1], nmap.inputs["Color"])
    return _engine_frame_normal(g, texel.outputs[1], nmap) if engine_frame else nmap.outputs["Normal"]


def use_engine_frame(mat: Any) -> bool:
    """Switch a Source-exact material built without ``engine_frame`` to it, in place: the Normal
    Map node's consumers read :func:`_engine_frame_normal` instead. False if there is nothing to
    switch (not Source-exact, already switched, or no normal map)."""
    if mat.get("source_phong_frame") != "normal-map" or mat.node_tree is None:
        return False
    tree = mat.node_tree
    nmaps = [n for n in tree.nodes if n.bl_idname == "ShaderNodeNormalMap"]
    if len(nmaps) != 1:
        return False
    nmap = nmaps[0]
    consumers = [lk.to_socket for lk in tree.links if lk.from_node == nmap]
    colour = nmap.inputs["Color"]
    texel = colour.links[0].from_socket if colour.is_linked else tuple(colour.default_value)[:3]
    before = {n.name for n in tree.nodes}
    normal = _engine_frame_normal(Graph(tree), texel, nmap)
    for socket in consumers:
        tree.links.new(normal, socket)
    mat["source_phong_frame"] = "engine"
    if "source_phong_built" in mat:  # the importer's record of built nodes (not user edits to keep)
        import json

        added = [n.name for n in tree.nodes if n.name not in before]
        mat["source_phong_built"] = json.dumps(sorted(json.loads(mat["source_phong_built"]) + added))
    return True


def _engine_frame_normal(g: Graph, texel: Value, nmap: Any) -> Any:
    """spec §2.2 N = normalize(S n.x + T n.y + Nv n.z) with n = 2 texel - 1 (not renormalised) and
    S, T, Nv the engine's per-vertex tangent, binormal normalize(cross(N, S) w) and normal, as the
    mesh's corner attributes hold them (mesh_frame.py), interpolated and not renormalised (spec
    §2.1). ``texel`` has green flipped for Blender's bitangent (the Normal Map node's input): the
    engine's binormal points the other way, so n.y = 1 - 2 texel.y. Taken to world space as
    vectors (the engine's vertex shader applies the model matrix to all three). Where the mesh
    has no such attributes (the tangent w reads 0, never ±1), the Normal Map node ``nmap``."""
    from ..mesh_frame import BINORMAL_ATTRIBUTE, TANGENT_ATTRIBUTE, TANGENT_W_ATTRIBUTE, VERTEX_NORMAL_ATTRIBUTE

    def attribute(name: str, output: str = "Vector") -> Any:
        node = g.node("ShaderNodeAttribute", attribute_type="GEOMETRY")
        node.attribute_name = name
        return node.outputs[output]

    def to_world(vec: Any) -> Any:
        node = g.node("ShaderNodeVectorTransform", vector_type="VECTOR", convert_from="OBJECT", convert_to="WORLD")
        g.feed(node.inputs[0], vec)
        return node.outputs[0]

    x, y, z = g.separate(texel)
    n = (g.madd(x, 2.0, -1.0), g.madd(y, -2.0, 1.0), g.madd(z, 2.0, -1.0))
    total: Value = (0.0, 0.0, 0.0)
    for name, c in zip((TANGENT_ATTRIBUTE, BINORMAL_ATTRIBUTE, VERTEX_NORMAL_ATTRIBUTE), n, strict=True):
        total = g.vadd(total, g.vscale(to_world(attribute(name)), c))
    exact = g.vmath("NORMALIZE", total)
    no_frame = g.math("LESS_THAN", g.math("ABSOLUTE", attribute(TANGENT_W_ATTRIBUTE, "Fac")), 0.5)
    pick = g.node("ShaderNodeMix", data_type="VECTOR", clamp_factor=True)  # a + t (b - a): a exactly at t = 0
    g.feed(pick.inputs[0], no_frame)
    g.feed(pick.inputs[4], exact)
    g.links.new(nmap.outputs["Normal"], pick.inputs[5])
    return pick.outputs[1]


def _kind(obj: Any) -> str:
    from ..lights import slot_kind

    return slot_kind(obj)


def _material_name(m: SourceMaterial) -> str:
    stem = m.path.replace("\\", "/").rsplit("/", 1)[-1]
    return stem[:-4] if stem.lower().endswith(".vmt") else stem or "Source Phong material"
