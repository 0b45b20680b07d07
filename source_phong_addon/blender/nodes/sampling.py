"""Exact texture filtering in nodes: the bilinear of ``core.texture.sample`` from 4 'Closest' taps.

Why: EEVEE filters on the GPU (sampler weights of a few bits, and whatever the driver does), so
its Linear lookups of a sharp texture (a checker) differ from the model's float bilinear by many
8-bit levels at texel edges, while Cycles filters in float. Doing the bilinear in the material
from four nearest-texel lookups placed at texel *centres* (where any rounding of the coordinate
still lands on the same texel) with float weights gives the model's value in both engines.

Coordinates are Blender's (v up; images are stored bottom row first, blender/images.py): the
bilinear weights are symmetric, so this is the same filter as the model's top-down one.

Envmap cubes (spec §2.11) are one atlas image, the six faces stacked (``images.cube_atlas``),
looked up with the major-axis face rule of ``core.model.cube_face_coordinates`` and a bilinear
clamped at each face's edges, as ``core.model.sample_cube``.
"""

from __future__ import annotations

from typing import Any

from .graph import Graph, Value, is_const

TAPS = "Source Phong taps "  # the name prefix of the groups that place the 4 taps
EXACT = True  # module default: exact 4-tap filtering (False: the engines' own Linear filtering)


def _vnode(g: Graph, op: str, *inputs: Value) -> Any:
    n = g.node("ShaderNodeVectorMath", operation=op)
    for i, v in enumerate(inputs):
        g.feed(n.inputs[i], v)
    return n.outputs[0]


def _mix_vec(g: Graph, a: Any, b: Any, t: Value) -> Any:
    """(1 - t) a + t b on colours/vectors (Mix node, uniform factor)."""
    n = g.node("ShaderNodeMix", data_type="VECTOR")
    g.feed(n.inputs[0], t)
    g.feed(n.inputs[4], a)
    g.feed(n.inputs[5], b)
    return n.outputs[1]


def _mix_float(g: Graph, a: Any, b: Any, t: Value) -> Any:
    n = g.node("ShaderNodeMix", data_type="FLOAT")
    n.clamp_factor = False
    g.feed(n.inputs[0], t)
    g.feed(n.inputs[2], a)
    g.feed(n.inputs[3], b)
    return n.outputs[0]


def _tap(g: Graph, image: Any, vector: Any, extension: str) -> tuple[Any, Any]:
    node = g.node("ShaderNodeTexImage", interpolation="Closest", extension=extension)
    node.image = image
    g.links.new(vector, node.inputs["Vector"])
    return node.outputs["Color"], node.outputs["Alpha"]


def constant_texel(image: Any) -> tuple[tuple[float, float, float], float] | None:
    """A 1×1 image is one value (the model reads it as a constant too): fold it."""
    if tuple(image.size) != (1, 1):
        return None
    r, gg, b, a = (float(v) for v in image.pixels[:4])
    return (r, gg, b), a


def bilinear(g: Graph, image: Any, uv: Value, *, clamp_s: bool = False, clamp_t: bool = False,
             alpha: bool = True, exact: bool | None = None, frames: int = 1,
             frame: Value = 0.0, srgb: bool = False) -> tuple[Value, Value]:
    """(rgb, alpha) of ``image`` at ``uv``: core.texture.sample (texel centres at (i + 0.5)/size,
    repeat, or clamp per axis), as float math around four Closest lookups.

    ``frames`` > 1: ``image`` is a frame atlas (``images.frame_atlas``: ``frames`` equal frames
    stacked, frame 0 at the top) and ``frame`` (an integer 0 .. frames - 1) picks the one to
    sample; the taps wrap or clamp inside that frame, so nothing bleeds from its neighbours.

    ``srgb``: the texels are sRGB-encoded; each tap is decoded to linear before the blend (spec
    Q5: decode each texel, then filter). An engine's own Linear lookup cannot do that (Cycles
    interpolates, then decodes: kernel/svm/image.h ``svm_image_texture``), so it is always exact."""
    if frames < 2:
        const = constant_texel(image)
        if const is not None:
            return (_srgb_const(const[0]) if srgb else const[0]), const[1]
    exact = (EXACT if exact is None else exact) or frames > 1 or srgb
    both = clamp_s and clamp_t
    if not exact:
        node = g.node("ShaderNodeTexImage", interpolation="Linear", extension="EXTEND" if both else "REPEAT")
        node.image = image
        g.feed(node.inputs["Vector"], uv)
        return node.outputs["Color"], node.outputs["Alpha"]
    w, h = (int(v) for v in image.size)
    taps = g.node("ShaderNodeGroup")
    if frames > 1:
        taps.node_tree = _frame_taps_group(w, h // frames, frames, clamp_s, clamp_t)
        g.feed(taps.inputs[1], frame)
    else:
        taps.node_tree = _taps_group(w, h, clamp_s, clamp_t)
    g.feed(taps.inputs[0], uv)
    mix = g.node("ShaderNodeGroup")
    mix.node_tree = _mix_group(srgb)
    # wrap/clamp of the integer taps by the sampler (an atlas's taps are inside their frame)
    extension = "EXTEND" if both or frames > 1 else "REPEAT"
    for i in range(4):
        c, a = _tap(g, image, taps.outputs[i], extension)
        g.links.new(c, mix.inputs[i])
        if alpha:
            g.links.new(a, mix.inputs[4 + i])
    g.links.new(taps.outputs[4], mix.inputs[8])
    g.links.new(taps.outputs[5], mix.inputs[9])
    return mix.outputs[0], (mix.outputs[1] if alpha else 1.0)


def _new_group(name: str, inputs: list[tuple[str, str]], outputs: list[tuple[str, str]]) -> tuple[Any, Graph]:
    import bpy

    tree = bpy.data.node_groups.new(name, "ShaderNodeTree")
    for n, t in inputs:
        tree.interface.new_socket(n, in_out="INPUT", socket_type=t)
    for n, t in outputs:
        tree.interface.new_socket(n, in_out="OUTPUT", socket_type=t)
    return tree, Graph(tree)


_TAP_OUTPUTS = [("T00", "NodeSocketVector"), ("T10", "NodeSocketVector"), ("T01", "NodeSocketVector"),
                ("T11", "NodeSocketVector"), ("Fx", "NodeSocketFloat"), ("Fy", "NodeSocketFloat")]


def _lattice(g: Graph, uv: Value, w: int, h: int) -> tuple[Any, Value, Value]:
    """The bilinear's start texel p0 = floor(uv * size - 0.5) at ``uv`` and its weights fx, fy."""
    p = _vnode(g, "MULTIPLY_ADD", uv, (float(w), float(h), 0.0), (-0.5, -0.5, 0.0))
    p0 = _vnode(g, "FLOOR", p)
    fx, fy, _ = g.separate(_vnode(g, "SUBTRACT", p, p0))
    return p0, fx, fy


def _clamp_index(g: Graph, idx: Any, w: int, h: int, clamp_s: bool, clamp_t: bool) -> Any:
    """A texel index clamped into the texture on the clamped axes (a free axis gets +-1e9: untouched)."""
    lo = (0.0 if clamp_s else -1e9, 0.0 if clamp_t else -1e9, 0.0)
    hi = (w - 1.0 if clamp_s else 1e9, h - 1.0 if clamp_t else 1e9, 0.0)
    return _vnode(g, "MINIMUM", _vnode(g, "MAXIMUM", idx, lo), hi)


def _taps_group(w: int, h: int, clamp_s: bool, clamp_t: bool) -> Any:
    """Shared per (size, clamp): UV -> the 4 texel-centre coordinates and the weights fx, fy.
    Groups keep each material small (build time); both engines inline them."""
    import bpy

    name = f"{TAPS}{w}x{h}{' cs' if clamp_s else ''}{' ct' if clamp_t else ''}"
    tree = bpy.data.node_groups.get(name)
    if tree is not None:
        return tree
    tree, g = _new_group(name, [("UV", "NodeSocketVector")], _TAP_OUTPUTS)
    inp, out = g.node("NodeGroupInput"), g.node("NodeGroupOutput")
    p0, fx, fy = _lattice(g, inp.outputs[0], w, h)
    scale = (1.0 / w, 1.0 / h, 0.0)
    mixed = (clamp_s or clamp_t) and not (clamp_s and clamp_t)
    i = 0
    for dy in (0, 1):
        for dx in (0, 1):
            if mixed:  # one clamped axis: clamp that index here, let REPEAT wrap the other
                idx = _clamp_index(g, _vnode(g, "ADD", p0, (dx, dy, 0.0)), w, h, clamp_s, clamp_t)
                vec_out = _vnode(g, "MULTIPLY_ADD", idx, scale, (0.5 / w, 0.5 / h, 0.0))
            else:
                vec_out = _vnode(g, "MULTIPLY_ADD", p0, scale, ((dx + 0.5) / w, (dy + 0.5) / h, 0.0))
            g.links.new(vec_out, out.inputs[i])
            i += 1
    g.links.new(fx, out.inputs[4])
    g.links.new(fy, out.inputs[5])
    return tree


def _frame_taps_group(w: int, h: int, frames: int, clamp_s: bool, clamp_t: bool) -> Any:
    """``_taps_group`` for frame ``Frame`` of an atlas of ``frames`` w x h frames (frame 0 at the
    top, so at Blender rows (frames - 1 - Frame) * h ..): every tap index is wrapped (REPEAT) or
    clamped inside the frame here, then placed in the atlas."""
    import bpy

    name = f"{TAPS}{w}x{h}x{frames}{' cs' if clamp_s else ''}{' ct' if clamp_t else ''}"
    tree = bpy.data.node_groups.get(name)
    if tree is not None:
        return tree
    tree, g = _new_group(name, [("UV", "NodeSocketVector"), ("Frame", "NodeSocketFloat")], _TAP_OUTPUTS)
    inp, out = g.node("NodeGroupInput"), g.node("NodeGroupOutput")
    p0, fx, fy = _lattice(g, inp.outputs[0], w, h)
    # texel centre of frame row j in the atlas: ((frames - 1 - Frame) * h + j + 0.5) / (frames * h)
    row0 = g.madd(inp.outputs[1], -float(h), (frames - 1) * h + 0.5)
    scale = (1.0 / w, 1.0 / (frames * h), 0.0)
    offset = _vnode(g, "MULTIPLY", g.combine(0.5, row0, 0.0), scale)
    i = 0
    for dy in (0, 1):
        for dx in (0, 1):
            idx = _vnode(g, "ADD", p0, (float(dx), float(dy), 0.0)) if (dx or dy) else p0
            if clamp_s or clamp_t:
                idx = _clamp_index(g, idx, w, h, clamp_s, clamp_t)
            if not (clamp_s and clamp_t):  # i - n * floor(i / n): exact on integers
                wrap = (1e9 if clamp_s else float(w), 1e9 if clamp_t else float(h), 1.0)
                idx = _vnode(g, "WRAP", idx, wrap, (0.0, 0.0, 0.0))
            g.links.new(_vnode(g, "MULTIPLY_ADD", idx, scale, offset), out.inputs[i])
            i += 1
    g.links.new(fx, out.inputs[4])
    g.links.new(fy, out.inputs[5])
    return tree


MIX_GROUP = "Source Phong bilinear mix"
SRGB_GROUP = "Source Phong sRGB decode"
SRGB_THRESHOLD = 0.04045


def _mix_group(srgb: bool = False) -> Any:
    """Shared: 4 taps (colour, alpha) and fx, fy -> the bilinear (1 - fy)((1 - fx) c00 + fx c10) + ...;
    ``srgb``: each colour tap decoded first (alpha is linear)."""
    import bpy

    name = MIX_GROUP + (" sRGB" if srgb else "")
    tree = bpy.data.node_groups.get(name)
    if tree is not None:
        return tree
    col, flt = "NodeSocketColor", "NodeSocketFloat"
    names = ("00", "10", "01", "11")
    tree, g = _new_group(name, [*((f"C{n}", col) for n in names), *((f"A{n}", flt) for n in names),
                                ("Fx", flt), ("Fy", flt)], [("Color", col), ("Alpha", flt)])
    inp, out = g.node("NodeGroupInput"), g.node("NodeGroupOutput")
    c = [srgb_decode(g, inp.outputs[i]) if srgb else inp.outputs[i] for i in range(4)]
    a = [inp.outputs[4 + i] for i in range(4)]
    fx, fy = inp.outputs[8], inp.outputs[9]
    g.links.new(_mix_vec(g, _mix_vec(g, c[0], c[1], fx), _mix_vec(g, c[2], c[3], fx), fy), out.inputs[0])
    g.links.new(_mix_float(g, _mix_float(g, a[0], a[1], fx), _mix_float(g, a[2], a[3], fx), fy), out.inputs[1])
    return tree


def srgb_decode(g: Graph, rgb: Any) -> Any:
    """spec §2.14 sRGB -> linear of one texel, in 6 vector nodes (a shared group):
    c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055)^2.4, the branch chosen per channel by
    ceil(c - 0.04045) as a clamped factor (0 at and below the threshold, 1 above it).
    A constant (a 1x1 texture folded at build time) is decoded here, with no node."""
    if is_const(rgb):
        return _srgb_const(rgb)
    node = g.node("ShaderNodeGroup")
    node.node_tree = _srgb_group()
    g.links.new(rgb, node.inputs[0])
    return node.outputs[0]


def _srgb_const(rgb: tuple) -> tuple[float, float, float]:
    from ...core.model import srgb_to_linear

    return tuple(float(v) for v in srgb_to_linear(rgb[:3]))  # type: ignore[return-value]


def _srgb_group() -> Any:
    import bpy

    group = bpy.data.node_groups.get(SRGB_GROUP)
    if group is not None and group.get("source_phong_version") == 3:
        return group
    if group is None:
        group = bpy.data.node_groups.new(SRGB_GROUP, "ShaderNodeTree")
        group.interface.new_socket("Color", in_out="INPUT", socket_type="NodeSocketColor")
        group.interface.new_socket("Color", in_out="OUTPUT", socket_type="NodeSocketColor")
    group.nodes.clear()
    group["source_phong_version"] = 3
    sg = Graph(group)
    inp, out = sg.node("NodeGroupInput"), sg.node("NodeGroupOutput")
    c = inp.outputs[0]
    low = sg.vscale(c, 1.0 / 12.92)  # a Mix node: cheaper than Vector Math in Cycles' SVM
    shifted = sg.node("ShaderNodeVectorMath", operation="MULTIPLY_ADD")
    sg.links.new(c, shifted.inputs[0])
    shifted.inputs[1].default_value = (1.0 / 1.055,) * 3
    shifted.inputs[2].default_value = (0.055 / 1.055,) * 3
    gamma = sg.node("ShaderNodeGamma")  # pow per channel for a positive base (both engines)
    sg.links.new(shifted.outputs[0], gamma.inputs["Color"])
    gamma.inputs["Gamma"].default_value = 2.4
    step = sg.node("ShaderNodeVectorMath", operation="CEIL")
    sg.links.new(sg.vmath("SUBTRACT", c, (SRGB_THRESHOLD,) * 3), step.inputs[0])
    mix = sg.node("ShaderNodeMix", data_type="VECTOR", factor_mode="NON_UNIFORM", clamp_factor=True)
    sg.links.new(step.outputs[0], mix.inputs[1])
    sg.links.new(low, mix.inputs[4])
    sg.links.new(gamma.outputs[0], mix.inputs[5])
    sg.links.new(mix.outputs[1], out.inputs[0])
    return group


def _ge(g: Graph, a: Value, b: Value) -> Value:
    """a >= b as 1/0 (the model's comparisons are >=)."""
    return g.sub(1.0, g.math("LESS_THAN", a, b))


def cube_face_coordinates(g: Graph, R: Value) -> tuple[Value, Value, Value]:
    """core.model.cube_face_coordinates in nodes: (face 0..5, u, v) with D3D face coordinates
    (u right, v down), major axis by >= ties, sc/tc per face; each term is a 0/1 selection."""
    x, y, z = g.separate(R)
    ax, ay, az = g.separate(_vnode(g, "ABSOLUTE", R))
    xm = g.mul(_ge(g, ax, ay), _ge(g, ax, az))
    ym = g.mul(g.sub(1.0, xm), _ge(g, ay, az))
    zm = g.sub(g.sub(1.0, xm), ym)
    sx, sy, sz = _ge(g, x, 0.0), _ge(g, y, 0.0), _ge(g, z, 0.0)
    ma = g.add(g.add(g.mul(xm, ax), g.mul(ym, ay)), g.mul(zm, az))
    face = g.add(g.add(g.mul(xm, g.sub(1.0, sx)), g.mul(ym, g.sub(3.0, sy))), g.mul(zm, g.sub(5.0, sz)))

    def sign(s: Value) -> Value:  # 0/1 -> -1/+1
        return g.madd(s, 2.0, -1.0)

    sc = g.add(g.add(g.mul(g.mul(xm, z), g.sub(0.0, sign(sx))), g.mul(ym, x)), g.mul(g.mul(zm, x), sign(sz)))
    tc = g.add(g.mul(g.sub(0.0, y), g.add(xm, zm)), g.mul(g.mul(ym, z), sign(sy)))
    u = g.madd(g.math("DIVIDE", sc, ma), 0.5, 0.5)
    v = g.madd(g.math("DIVIDE", tc, ma), 0.5, 0.5)
    return face, u, v


def cube(g: Graph, atlas: Any, R: Value) -> Value:
    """Linear rgb of an envmap cube atlas along R: core.model.sample_cube (bilinear, clamped at
    the edges of each face, no seamless filtering). An atlas of sRGB texels (``images.CUBE_DECODE``)
    has each tap decoded before the blend, as core.model decodes the faces, then filters (spec
    §2.14, Q5); an atlas without the mark holds linear texels."""
    from ..images import CUBE_DECODE

    srgb = atlas.get(CUBE_DECODE) == "sRGB"
    w, h6 = (int(v) for v in atlas.size)
    h = h6 // 6
    face, u, v = cube_face_coordinates(g, R)
    p0, fx, fy = _lattice(g, g.combine(u, v, 0.0), w, h)
    # atlas row of face f, D3D row r: f * h + r (images.cube_atlas)
    offset = g.combine(0.5 / w, g.madd(face, 1.0 / 6.0, 0.5 / h6), 0.0)
    scale = (1.0 / w, 1.0 / h6, 0.0)
    taps = []
    for dy in (0, 1):
        for dx in (0, 1):
            idx = _vnode(g, "ADD", p0, (float(dx), float(dy), 0.0)) if (dx or dy) else p0
            idx = _clamp_index(g, idx, w, h, True, True)
            c = _tap(g, atlas, _vnode(g, "MULTIPLY_ADD", idx, scale, offset), "EXTEND")[0]
            taps.append(srgb_decode(g, c) if srgb else c)
    c00, c10, c01, c11 = taps
    return _mix_vec(g, _mix_vec(g, c00, c10, fx), _mix_vec(g, c01, c11, fx), fy)
