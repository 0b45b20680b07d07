"""Blender-lit mode: the engine's diffuse and Phong lobe as Blender BSDFs (docs/blender_lit.md).

In this mode the material takes part in Blender's lighting (any number of lights, shadows,
world, GI) instead of evaluating ≤ 4 chosen lights itself. What is exact and what is not:

* **View-dependent factors, exact.** Mask, Fresnel ranges, boost and tint (spec §2.3, §2.6,
  §2.8) depend on N·V (and textures) only, never on the light, so they are built with math
  nodes from the shading normal and Geometry ▸ Incoming and multiplied into the BSDF colour:
  W = mask · F(N·V) · boost, colour = W · T.
* **Diffuse, approximate.** The engine's half-Lambert ((N·L/2 + 1/2)², spec §2.4) cannot be a
  BSDF (it lights the back half of the sphere); we use a Diffuse BSDF (Lambert), which under
  the core.lights unit mapping gives exactly albedo · Cl · N·L. The ambient cube becomes the
  world (its mean colour in the canonical scenes). The light warp has no BSDF equivalent.
* **Specular lobe, fitted.** A Glossy BSDF (GGX or Multiscatter GGX) whose roughness and colour
  compensation come from the fitted table of core.lobe_fit (colour = W · T · c(N·V)).
* **Specular lobe, exact (Cycles + OSL).** An OSL script node with Cycles' ``phong_ramp``
  closure (pow(R·L, k) · N·L) weighted by 2 / (k + 2) (core.lobe_fit.osl_normalisation).
  Needs ``scene.cycles.shading_system = True`` and the CPU device (``enable_osl``).
* **Not expressed:** the rim (a max() fold, spec §2.10), the phong warp (treated as white:
  mask without Fresnel), the envmap, detail textures and the $selfillumfresnel variant
  (plain self-illumination is an Emission).

The per-material parameters that change with the exponent live in named Value nodes
(``sp_k``, ``sp_roughness``, ``sp_scale``, ``sp_nv_power``) so :func:`set_exponent` can retarget a
material without rebuilding it (and without an EEVEE shader recompile).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from ...core import lobe_fit
from ...core.model import constant_exponent, shader_constants
from ...core.params import SourceMaterial
from ...core.texture import Texture
from .graph import Graph, Value, is_const
from .material import new_material

LOBES = ("bsdf", "osl")
DISTRIBUTIONS = ("GGX", "MULTI_GGX")
PARTS = ("diffuse", "specular", "selfillum")
OSL_TEXT = "Source Phong lobe.osl"
OSL_SOURCE = """\
// Source Phong: the engine's lobe pow(saturate(R.L), k) * saturate(N.L) (spec §2.7).
// Cycles' phong_ramp evaluates colour * (k + 2) / (2 pi) * pow(R.L, k) * N.L and a Blender light
// of irradiance E is Cl = E / pi in engine units (core.lights), so Weight = W * 2 / (k + 2).
#include "stdcycles.h"
shader source_phong_lobe(normal Normal = N, float Exponent = 150.0, color Weight = color(1.0),
                         output closure color BSDF = 0)
{
  color ramp[8] = {color(1.0), color(1.0), color(1.0), color(1.0),
                   color(1.0), color(1.0), color(1.0), color(1.0)};
  float k = max(Exponent, 0.0);
  BSDF = Weight * (2.0 / (k + 2.0)) * phong_ramp(Normal, k, ramp);
}
"""


# --- scene settings ---------------------------------------------------------------------------------


def enable_osl(scene: Any) -> None:
    """OSL in Cycles: CPU device, shading_system on; make ``oslquery`` importable (bpy wheels
    ship it next to OpenImageIO, off sys.path; Blender ≥ 4.5 needs it to compile a script)."""
    from ...core.oiio import openimageio

    openimageio()  # puts Blender's bundled site-packages (oslquery, OpenImageIO) on sys.path
    scene.cycles.device = "CPU"
    scene.cycles.shading_system = True


def osl_text() -> Any:
    import bpy

    text = bpy.data.texts.get(OSL_TEXT)
    if text is None:
        text = bpy.data.texts.new(OSL_TEXT)
        text.write(OSL_SOURCE)
    return text


# --- the material -----------------------------------------------------------------------------------


def build_blender_lit(
    material: SourceMaterial,
    textures: Mapping[str, Texture],
    *,
    engine: str = "cycles",
    lobe: str = "bsdf",
    distribution: str = "GGX",
    parts: Iterable[str] = PARTS,
    name: str | None = None,
    table: lobe_fit.LobeTable | None = None,
) -> Any:
    """A new Blender material in Blender-lit mode (module docstring).

    ``engine`` picks the fitted table (cycles / eevee); ``lobe`` "bsdf" (fitted Glossy BSDF) or
    "osl" (exact, Cycles with OSL only: call :func:`enable_osl` on the scene); ``parts`` the
    terms to include (the report renders "specular" alone to measure the lobe).
    """

    from .material import apply_opacity
    from .unlit import build_unlit_material, is_unlit

    if is_unlit(material):  # no lighting to take part in: the same unlit material in both modes
        return build_unlit_material(material, textures, name=name, engine=engine)

    if lobe not in LOBES:
        raise ValueError(f"lobe {lobe!r}: expected one of {LOBES}")
    if distribution not in DISTRIBUTIONS:
        raise ValueError(f"distribution {distribution!r}: expected one of {DISTRIBUTIONS}")
    parts = set(parts)
    if parts - set(PARTS):
        raise ValueError(f"parts {sorted(parts - set(PARTS))}: expected some of {PARTS}")
    table = table or lobe_fit.table_for(engine, distribution)
    c = shader_constants(material, textures)

    mat, g = new_material(name or f"{_stem(material)} (Blender-lit)")
    mat["source_phong_mode"] = "blender-lit"
    mat["source_phong_lobe"] = lobe
    mat["source_phong_table"] = table.name
    mat["source_phong_path"] = material.path

    uv = g.node("ShaderNodeUVMap").outputs["UV"]
    tex = {r: t for r, t in textures.items() if t is not None and (material.has(r) or r in ("base", "bump"))}
    base_rgb, base_a, bump_a, e_rgb, normal = _surface(g, material, c, tex, uv)
    # spec §2.1 / §7 step 4: V = Geometry ▸ Incoming (unit, towards the eye); N·V may be < 0.
    geo = g.node("ShaderNodeNewGeometry")
    ndv = g.dot(normal, geo.outputs["Incoming"])

    shaders: list[Any] = []
    albedo = _albedo(g, material, base_rgb, base_a)
    si_mask: Value = 0.0
    if material.selfillum is not None and "selfillum" in parts and not material.selfillum.fresnel:
        si_mask = _selfillum_mask(g, material, tex, uv, base_a)
        shaders.append(_selfillum_emission(g, material, albedo, si_mask))
    if "diffuse" in parts:
        shaders.append(_diffuse_bsdf(g, albedo, si_mask, normal))
    if "specular" in parts and c.skin:
        weight = _specular_weight(g, c, ndv, base_rgb, base_a, bump_a, e_rgb)
        k = _exponent(g, c, e_rgb)
        if lobe == "osl":
            shaders.append(osl_lobe(g, normal, weight, k))
        else:
            shaders.append(glossy_lobe(g, normal, ndv, weight, k, table, distribution))

    shader = _sum_shaders(g, shaders)
    alpha = _alpha(g, material, c, base_a) if _uses_alpha(material) else 1.0
    shader = apply_opacity(g, mat, material, shader, alpha, engine, tex.get("base"))  # blending, culling
    out = g.node("ShaderNodeOutputMaterial")
    g.links.new(shader, out.inputs["Surface"])
    return mat


def _surface(g: Graph, material: SourceMaterial, c: Any, tex: Mapping[str, Texture],
             uv: Any) -> tuple[Value, Value, Value, Value, Any]:
    """spec §7 steps 1-2, as in Source-exact mode (same lookups, same sRGB decode, same normal):
    (base rgb, base alpha, bump alpha, exponent texel rgb, shading normal)."""
    from .material import _image_lookup, _shading_normal

    need_exp = not c.fast and "exponent" in tex and (
        c.exp_source in ("texture", "factor") or c.tint is None)
    need_bump = "bump" in tex and not (c.fast or c.bamask)
    sampled = {r: _image_lookup(g, tex[r], uv) for r, want in
               (("base", "base" in tex), ("bump", need_bump), ("exponent", need_exp)) if want}
    base_rgb, base_a = sampled.get("base", ((1.0, 1.0, 1.0), 1.0))  # linear: decoded per texel
    bump_rgb, bump_a = sampled.get("bump", (None, 1.0))
    e_rgb, _ = sampled.get("exponent", ((1.0, 1.0, 1.0), 1.0))
    return base_rgb, base_a, bump_a, e_rgb, _shading_normal(g, material, bump_rgb)


def _selfillum_emission(g: Graph, material: SourceMaterial, albedo: Value, si_mask: Value) -> Any:
    """spec §2.9 self-illumination as an Emission: $selfillumtint · albedo · mask."""
    assert material.selfillum is not None
    emit = g.node("ShaderNodeEmission")
    g.feed(emit.inputs["Color"], g.vmul(g.vmul(tuple(material.selfillum.tint), albedo), si_mask))
    emit.inputs["Strength"].default_value = 1.0
    return emit.outputs[0]


def _diffuse_bsdf(g: Graph, albedo: Value, si_mask: Value, normal: Any) -> Any:
    """spec §2.4, §2.9 diffuse as a Diffuse BSDF: albedo where self-illumination does not replace it."""
    diffuse = g.node("ShaderNodeBsdfDiffuse")
    if is_const(si_mask) and si_mask == 0.0:
        lit_share: Value = 1.0
    elif g.is_scalar(si_mask):
        lit_share = g.sub(1.0, si_mask)
    else:
        lit_share = g.vmath("SUBTRACT", (1.0, 1.0, 1.0), si_mask)
    g.feed(diffuse.inputs["Color"], g.vmul(albedo, lit_share))
    g.links.new(normal, diffuse.inputs["Normal"])
    return diffuse.outputs[0]


def glossy_lobe(g: Graph, normal: Any, ndv: Value, weight: Value, k: Value, table: lobe_fit.LobeTable,
                distribution: str = "GGX") -> Any:
    """Glossy BSDF with roughness(k) and colour weight · c(N·V) (core.lobe_fit.compensation)."""
    roughness, scale, power = _lobe_parameters(g, k, table)
    n = g.math("MAXIMUM", g.math("MINIMUM", ndv, 1.0), 0.0)
    alpha = g.mul(roughness, roughness)
    a2 = g.mul(alpha, alpha)
    # c_peak = 4 a² n sqrt(n² + a² (1 - n²))
    n2 = g.mul(n, n)
    root = g.math("SQRT", g.add(n2, g.mul(a2, g.sub(1.0, n2))))
    peak = g.mul(g.mul(g.mul(4.0, a2), n), root)
    comp = g.mul(g.mul(scale, g.math("POWER", g.math("MAXIMUM", n, lobe_fit.MIN_NV), power)), peak)
    bsdf = g.node("ShaderNodeBsdfGlossy")
    bsdf.distribution = distribution
    g.feed(bsdf.inputs["Color"], g.vmul(weight, comp))
    g.feed(bsdf.inputs["Roughness"], roughness)
    g.links.new(normal, bsdf.inputs["Normal"])
    return bsdf.outputs[0]


def osl_lobe(g: Graph, normal: Any, weight: Value, k: Value) -> Any:
    """The exact lobe: Cycles' phong_ramp closure, normalised in the script (OSL_SOURCE)."""
    node = g.node("ShaderNodeScript")
    node.mode = "INTERNAL"
    node.script = osl_text()
    if "Weight" not in node.inputs:
        raise RuntimeError("the OSL lobe did not compile (is Cycles' OSL available? enable_osl(scene) first)")
    g.links.new(normal, node.inputs["Normal"])
    g.feed(node.inputs["Exponent"], k)
    g.feed(node.inputs["Weight"], weight)
    return node.outputs["BSDF"]


def set_exponent(mat: Any, k: float, table: lobe_fit.LobeTable | None = None) -> None:
    """Retarget a Blender-lit material built with a constant exponent to exponent ``k``."""
    nodes = mat.node_tree.nodes
    table = table or lobe_fit.TABLES.get(mat.get("source_phong_table", ""), None) or lobe_fit.table_for()
    r, s, p = lobe_fit.lobe_parameters(k, table)
    if nodes.get("sp_k") is None:
        raise ValueError(f"material {mat.name!r} has no sp_k node (its exponent is not a constant)")
    for name, value in (("sp_k", k), ("sp_roughness", r), ("sp_scale", s), ("sp_nv_power", p)):
        node = nodes.get(name)  # the OSL lobe has only sp_k
        if node is not None:
            node.outputs[0].default_value = float(value)


# --- anchors: other importers' Principled BSDF setups (anchors.md) ----------------------------------


def build_anchor(material: SourceMaterial, textures: Mapping[str, Texture], formula: str, *,
                 specular_only: bool = True, name: str | None = None) -> Any:
    """A Principled BSDF with roughness from ``formula`` (sourceio / plumber), as those
    importers set it up: Specular IOR Level 0.5 (their value at $phongboost 1), no Fresnel
    ranges, tint or mask. ``specular_only``: black base colour, so only the specular lobe shows;
    otherwise $basetexture is the Base Color and $bumpmap the normal, as those importers wire them.
    The exponent lives in a Value node ``sp_k`` (see :func:`set_anchor_exponent`)."""

    from .material import _image_lookup, _shading_normal

    rough = lobe_fit.ANCHORS[formula]
    c = shader_constants(material, textures)
    k = constant_exponent(c)
    k = 150.0 if k is None else k
    mat, g = new_material(name or f"{_stem(material)} ({formula})")
    mat["source_phong_mode"] = f"anchor-{formula}"
    uv = g.node("ShaderNodeUVMap").outputs["UV"]
    base_rgb, bump_rgb = (1.0, 1.0, 1.0), None
    if not specular_only:
        if textures.get("base") is not None:
            base_rgb, _ = _image_lookup(g, textures["base"], uv)  # decoded per texel when sRGB
        if textures.get("bump") is not None:
            bump_rgb, _ = _image_lookup(g, textures["bump"], uv)
    bsdf = g.node("ShaderNodeBsdfPrincipled")
    bsdf.name = "sp_principled"
    if bump_rgb is not None:  # $bumpmap as the normal, as those importers wire it; else the mesh's
        g.links.new(_shading_normal(g, material, bump_rgb), bsdf.inputs["Normal"])
    bsdf.inputs["Roughness"].default_value = rough(k)
    bsdf.inputs["Metallic"].default_value = 0.0
    level = "Specular IOR Level" if "Specular IOR Level" in bsdf.inputs else "Specular"
    bsdf.inputs[level].default_value = 0.5
    if specular_only:
        bsdf.inputs["Base Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    else:
        g.feed(bsdf.inputs["Base Color"], base_rgb)
    mat["source_phong_k"] = float(k)
    out = g.node("ShaderNodeOutputMaterial")
    g.links.new(bsdf.outputs[0], out.inputs["Surface"])
    return mat


def set_anchor_exponent(mat: Any, k: float) -> None:
    formula = mat["source_phong_mode"].removeprefix("anchor-")
    mat.node_tree.nodes["sp_principled"].inputs["Roughness"].default_value = lobe_fit.ANCHORS[formula](k)
    mat["source_phong_k"] = float(k)


# --- pieces -----------------------------------------------------------------------------------------


def _value(g: Graph, name: str, value: float) -> Any:
    node = g.node("ShaderNodeValue")
    node.name = node.label = name
    node.outputs[0].default_value = float(value)
    return node.outputs[0]


def _exponent(g: Graph, c: Any, e_rgb: Value) -> Value:
    """spec §2.5 k: a named constant, or 1 + 149 e.r / 1 + factor e.r per texel."""
    kc = constant_exponent(c)
    if kc is not None:
        return _value(g, "sp_k", kc)
    r = g.separate(e_rgb)[0]
    if c.exp_source == "factor" and c.exp_factor != 0.0:
        return g.add(1.0, g.mul(c.exp_factor, r))
    return g.add(1.0, g.mul(149.0, r))


def _lobe_parameters(g: Graph, k: Value, table: lobe_fit.LobeTable) -> tuple[Value, Value, Value]:
    """(roughness, scale, nv_power) of k: named Values for a constant k, else the table as a
    piecewise-linear function of log k in Map Range nodes (exactly lobe_fit.lobe_parameters)."""
    node = getattr(k, "node", None)
    if isinstance(k, (int, float)) or (node is not None and node.bl_idname == "ShaderNodeValue"):
        r, s, p = lobe_fit.lobe_parameters(float(k) if isinstance(k, (int, float)) else k.default_value, table)
        return _value(g, "sp_roughness", r), _value(g, "sp_scale", s), _value(g, "sp_nv_power", p)
    logk = g.math("LOGARITHM", g.math("MAXIMUM", k, 1e-6), math.e)
    xs = [math.log(v) for v in table.k]
    columns = []
    for ys in (table.roughness, table.scale, table.nv_power):
        total: Value = float(ys[0])
        for i in range(len(xs) - 1):
            seg = g.node("ShaderNodeMapRange", data_type="FLOAT", interpolation_type="LINEAR", clamp=True)
            g.feed(seg.inputs[0], logk)
            seg.inputs[1].default_value = xs[i]
            seg.inputs[2].default_value = xs[i + 1]
            seg.inputs[3].default_value = 0.0
            seg.inputs[4].default_value = float(ys[i + 1] - ys[i])
            total = g.add(total, seg.outputs[0])
        columns.append(total)
    # above the table: roughness * (k / k_last)^-1/4, at least MIN_ROUGHNESS (lobe_fit)
    beyond = g.math("POWER", g.math("MAXIMUM", g.mul(k, 1.0 / table.k[-1]), 1.0), -0.25)
    columns[0] = g.math("MAXIMUM", g.mul(columns[0], beyond), lobe_fit.MIN_ROUGHNESS)
    return columns[0], columns[1], columns[2]


def _fresnel(g: Graph, ranges: tuple[float, float, float], ndv: Value) -> Value:
    """spec §2.3 F = y + (f² - 0.5) · (f² ≥ 0.5 ? 2(z - y) : 2(y - x)), f = saturate(1 - N·V)."""
    x, y, z = ranges
    if x == y == z:
        return y
    f = g.saturate(g.sub(1.0, ndv))
    q = g.sub(g.mul(f, f), 0.5)
    slope = g.lerp(2.0 * (y - x), 2.0 * (z - y), g.math("GREATER_THAN", q, 0.0))
    return g.add(y, g.mul(q, slope))


def _specular_weight(g: Graph, c: Any, ndv: Value, base_rgb: Value, base_a: Value, bump_a: Value,
                     e_rgb: Value) -> Value:
    """spec §2.2, §2.6, §2.8: W · T = mask · F · boost · tint, a colour (view-dependent only)."""
    mask = base_a if (c.fast or c.bamask) else bump_a  # spec §7 step 2
    if c.luminance_mask:
        lum = g.dot(base_rgb, (0.3, 0.59, 0.11))
        mask = g.lerp(mask, lum, c.luminance_mask)
    if "phongwarp" not in c.roles:  # spec §2.8: Fresnel through the mask unless a phong warp
        mask = g.mul(mask, _fresnel(g, c.ranges, ndv))
    w = g.mul(mask, c.boost)
    if c.fast:
        tint: Value = (1.0, 1.0, 1.0)
    elif c.tint is not None:
        tint = tuple(float(v) for v in c.tint)
    else:  # spec §2.6: lerp(1, base, e.g), base before $color
        tint = g.vlerp((1.0, 1.0, 1.0), base_rgb, g.separate(e_rgb)[1])
    out = g.vmul(tint, w)
    return (float(out),) * 3 if isinstance(out, (int, float)) else out


def _albedo(g: Graph, m: SourceMaterial, base_rgb: Value, base_a: Value) -> Value:
    """spec §2.8 albedo = base ⊙ M (or the blend-tint formula)."""
    M = tuple(float(v) for v in m.color)
    if m.blend_tint_by_base_alpha:
        tinted = g.vlerp(g.vmul(base_rgb, M), M, m.blend_tint_color_over_base)
        return g.vlerp(base_rgb, tinted, base_a)
    return g.vmul(base_rgb, M)


def _selfillum_mask(g: Graph, m: SourceMaterial, tex: Mapping[str, Texture], uv: Any, base_a: Value) -> Value:
    from .material import _image_lookup

    if "selfillummask" in tex and m.has("selfillummask"):
        rgb, _ = _image_lookup(g, tex["selfillummask"], uv)
        return rgb  # read per RGB channel (spec §2.9)
    return base_a


def _alpha(g: Graph, m: SourceMaterial, c: Any, base_a: Value) -> Value:
    """spec §2.12 alpha."""
    if m.selfillum is not None or m.blend_tint_by_base_alpha:
        return c.alpha
    return g.lerp(g.mul(base_a, c.alpha), c.alpha, c.bamask)


def _uses_alpha(m: SourceMaterial) -> bool:
    from .specialise import uses_alpha

    return uses_alpha(m)


def _sum_shaders(g: Graph, shaders: list[Any]) -> Any:
    if not shaders:
        return _black(g)
    total = shaders[0]
    for s in shaders[1:]:
        add = g.node("ShaderNodeAddShader")
        g.links.new(total, add.inputs[0])
        g.links.new(s, add.inputs[1])
        total = add.outputs[0]
    return total


def _black(g: Graph) -> Any:
    emit = g.node("ShaderNodeEmission")
    emit.inputs["Strength"].default_value = 0.0
    return emit.outputs[0]


def _stem(m: SourceMaterial) -> str:
    stem = m.path.replace("\\", "/").rsplit("/", 1)[-1]
    return stem[:-4] if stem.lower().endswith(".vmt") else stem or "Source Phong material"
