"""The analytic engine model: the SDK 2013 skin (VertexLitGeneric Phong) pixel shader in numpy.

``evaluate`` follows spec §7 step by step on a G-buffer and returns linear RGB, alpha and, on
request, each term: one function per step or term, named as the spec names it (``base_colour``,
``tangent_normal_and_mask``, ``shading_normal``, ``view_vector``, ``fresnel_ranges``,
``reflect``, ``phong_exponent``, ``specular_tint``, ``ambient_cube``, ``diffuse_light``,
``phong_lobe``, ``envmap_term``, ``fresnel_mask``, ``albedo``, ``selfillum``, ``rim_term``,
``output_alpha``), called in that order by :func:`shade_block` on one block of pixels
(:class:`Pixels` in, :class:`Surface` for steps 1-5, :class:`Lighting` for step 6). The CPU
constants are core/model_constants.py; texture and cube lookups, scratch buffers and the block
gather/scatter are core/sampler.py; the G-buffer and the result are core/gbuffer.py.

It is the ground truth every render is judged against, so it is float64 wherever precision
matters (a 1e4 exponent loses the highlight in float32): geometry, lights, Fresnel, the lobes
and every sum.

Where the engine is undefined or would produce NaN/Inf, the model makes a documented choice
(docs/formats.md, "Numerics"):

* pow(0, 0) = 1: D3D9's legacy rule 0·(±inf) = 0 makes exp2(0·log2 0) = 1; Blender's Math POWER
  agrees, so the FASTPATH lobe without ``$phongexponent`` (k = 0) is 1 wherever N·L > 0.
* pow(0, k < 0) = 0 (the lobe ends where R·L <= 0, as Blender's POWER gives) and pow(x > 0,
  k < 0) is capped at FLT_MAX (3.4e38, the largest finite float32 a GPU register holds).
  Negative exponents come only from a negative ``$phongexponentfactor`` or a negative HDR texel.
* 0·inf never arises: every place the engine could make an infinity (the pow above, 1/0 in the
  attenuation) is capped first, so the products that follow are finite.
* Non-finite constants from a VMT (``atof("inf")``, ``nan``): NaN becomes the parameter's
  runtime default and ±inf becomes ±FLT_MAX; a warning names the field. NaN texels become 0 and
  texels are clamped to ±1e30 (inf included). G-buffer pixels with non-finite inputs are left out
  (rgb 0, alpha 0).
* Textures are filtered in float32 (texel lerp), with coordinates and weights found in float64;
  sRGB textures are decoded per texel first (spec Q5), raw ones filtered as stored. The base
  colour is float64 from step 1 on; any other texel combined only with constants stays float32
  (numpy keeps float32 for a Python float operand: 2·bump − 1, the rim mask, 1 + factor·e.r,
  mask·boost under a phong warp); its rounding (~6e-8) is far below the texel's own 1/255 step,
  and the first product with a float64 term (a light, N·L, the ambient cube) is float64.
* A zero-length shading normal (a bad normal map texel such as (128,128,128)): the engine's
  normalize gives NaN; the model falls back to the normalised interpolated vertex normal, then to
  V. A zero-length eye vector (camera on the surface) falls back to V = N.
"""


from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from .ambient_cube import AmbientCube, as_cube_array, sample_components
from .detail import detail_combine, detail_post_lighting, detail_uv
from .gbuffer import GBuffer, ModelResult, covered_pixels, flatten
from .lights import Light, light_vectors
from .model_constants import ShaderConstants, constant_exponent, needs_exponent_texture, shader_constants, uv_lookups
from .params import SourceMaterial
from .resolve import shader_model
from .sampler import (
    FLT_MAX,
    EnvCube,
    Rows,
    Sampler,
    Scratch,
    blocks,
    constant_texels,
    cube_face_coordinates,
    envmap_from_textures,
    finite_texture,
    gather_rows,
    linear_to_srgb,
    prepare_cube,
    sample_cube,
    sample_cube_texels,
    scatter_rows,
    shared_samplers,
    srgb_to_linear,
    to_display,
)
from .texture import Texture
from .vectors import ZERO_LENGTH, Vec, accumulate, dot, normalize, saturate, select

__all__ = [
    "FLT_MAX", "MAX_LIGHTS", "TERMS", "ZERO_LENGTH", "GBuffer", "ModelResult", "ShaderConstants", "constant_exponent",
    "cube_face_coordinates", "evaluate", "exponent_from_texel", "fresnel4", "fresnel_ranges", "linear_to_srgb",
    "phong_pow", "sample_cube", "shader_constants", "srgb_to_linear", "to_display", "needs_exponent_texture",
]

MAX_LIGHTS = 4  # spec §3: NUM_LIGHTS 0..4
# spec §1.1: missing $bumpmap binds the flat normal (127, 127, 255), alpha 1; white elsewhere.
FLAT_BUMP = (127.0 / 255.0, 127.0 / 255.0, 1.0, 1.0)
WHITE = (1.0, 1.0, 1.0, 1.0)
LIGHTWARP_V = 0.5  # spec Q9: tex1D on a 2D light warp; we read its middle row
TERMS = ("diffuse", "specular", "rim", "envmap", "selfillum")
CHUNK = 16384  # pixels per block: keeps the temporaries in cache


# --- colour and scalar formulas ---------------------------------------------------------------------


def fresnel_ranges(n_dot_v: np.ndarray, ranges: Sequence[float]) -> np.ndarray:
    """spec §2.3: F = lerp(x, y, 2 f^2) if f^2 < 0.5 else lerp(y, z, 2 f^2 - 1), f = saturate(1 - N·V);
    unclamped."""
    x, y, z = (float(v) for v in ranges)
    f = np.clip(1.0 - np.asarray(n_dot_v, dtype=np.float64), 0.0, 1.0)
    g = f * f - 0.5
    return y + g * np.where(g >= 0.0, 2.0 * (z - y), 2.0 * (y - x))


def fresnel4(n_dot_v: np.ndarray) -> np.ndarray:
    """spec §2.3: F4 = f^4, used only by the rim."""
    f = np.clip(1.0 - np.asarray(n_dot_v, dtype=np.float64), 0.0, 1.0)
    return (f * f) ** 2


def exponent_from_texel(r: np.ndarray | float) -> np.ndarray:
    """spec §2.5: k = 1 + 149 * R of the exponent texture (raw, 0..1): texel 0 -> 1, 255 -> 150."""
    return 1.0 + 149.0 * np.asarray(r, dtype=np.float64)


SQUARING_MAX = 64  # integer exponents up to this are powered by squaring (a few ulp, ~3x faster)


def _power_by_squaring(base: np.ndarray, k: int) -> np.ndarray:
    """base**k for an integer 1 <= k <= SQUARING_MAX by repeated squaring (within ~2 log2(k) ulp of
    np.power, e.g. the default rim exponent 4 is two multiplications); a new array."""
    square = base
    while not k & 1:  # the lowest set bit of k starts the product
        square = square * square
        k >>= 1
    result = square.copy() if square is base else square
    k >>= 1
    while k:
        square = square * square
        if k & 1:
            np.multiply(result, square, out=result)
        k >>= 1
    return result


def phong_pow(base: np.ndarray, k: np.ndarray | float) -> np.ndarray:
    """HLSL pow(base, k) for base in [0, 1] with the model's choices where it is undefined:
    pow(0, 0) = 1, pow(0, k < 0) = 0, results capped at FLT_MAX (module docstring)."""
    if np.ndim(k) == 0 and 1.0 <= k <= SQUARING_MAX and float(k).is_integer():
        return _power_by_squaring(np.asarray(base, dtype=np.float64), int(k))
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        s = np.power(base, k)
    if np.ndim(k) == 0:
        if k >= 0.0:
            return s
        return np.where(base > 0.0, np.minimum(s, FLT_MAX), 0.0)
    if not np.any(k < 0.0):
        return s
    return np.where((k < 0.0) & (base <= 0.0), 0.0, np.minimum(s, FLT_MAX))


# --- per-pixel inputs --------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Pixels:
    """One block of G-buffer pixels (see :class:`GBuffer`), vectors as component arrays (n,)."""

    position: Vec
    uv: np.ndarray  # (n, 2)
    normal: Vec | None  # the given shading normal, if any
    vertex_normal: Vec | None  # interpolated, not renormalised (spec §2.1)
    tangent: Vec | None
    binormal: Vec | None  # given as is, else cross(N, S) * binormal_sign
    binormal_sign: np.ndarray | None

    @property
    def n(self) -> int:
        return self.position[0].shape[0]

    @cached_property
    def unit_vertex_normal(self) -> tuple[Vec, np.ndarray]:
        """normalize(vertex normal) and its zero-length mask (fallbacks, self-illumination)."""
        assert self.vertex_normal is not None
        return normalize(self.vertex_normal)


@dataclass(frozen=True, eq=False)
class Texels:
    """The textures read at the pixels' UV, as filtered (float32 texels, or float64 stand-ins)."""

    base: np.ndarray  # (4, n) as stored (sRGB-encoded when the texture is)
    bump: np.ndarray  # (4, n)
    exponent: np.ndarray  # (4, n)
    selfillummask: np.ndarray | None  # (3, n)
    detail: np.ndarray | None = None  # (4, n) at the detail UV (sRGB-decoded unless mode 0)


@dataclass(frozen=True, eq=False)
class Surface:
    """What spec §7 steps 1-5 compute once per pixel, before the lights."""

    base: np.ndarray  # (3, n) linear base colour, step 1
    base_alpha: np.ndarray  # (n,)
    mask: np.ndarray  # the Phong mask before Fresnel, step 2
    normal: Vec  # N, step 3
    view: Vec  # V, step 4
    n_dot_v: np.ndarray  # N·V
    fresnel: np.ndarray  # F, step 5 (unclamped)
    reflected: Vec  # R = 2 N (N·V) - V
    exponent_texel: np.ndarray  # e (4, n), step 5b
    k: float | np.ndarray  # the Phong exponent
    tint: np.ndarray | None  # Tn (3, n) or (3, 1); None: 1 (FASTPATH)


def read_texels(uv_samplers: Sequence[Sampler], uv: np.ndarray, scratch: Scratch) -> Texels:
    """tex2D of every texture read at the G-buffer UV (those on one lattice in one lookup);
    an unbound texture reads as the engine's stand-in (spec §1.1)."""
    found: dict[str, np.ndarray] = {}
    for sampler in uv_samplers:
        found.update(sampler.lookup(uv, scratch))
    n = uv.shape[0]

    def get(role: str, default: Sequence[float]) -> np.ndarray:
        texels = found.get(role)
        return texels if texels is not None else constant_texels(default, n)

    return Texels(base=get("base", WHITE), bump=get("bump", FLAT_BUMP), exponent=get("exponent", WHITE),
                  selfillummask=found.get("selfillummask"))


# --- spec §7, one function per step -----------------------------------------------------------------


def base_colour(c: ShaderConstants, texels: Texels) -> tuple[np.ndarray, np.ndarray]:
    """§7 step 1: base = srgb_to_linear(base.rgb) (spec §2.14; the sampler decodes each texel
    before filtering, spec Q5), alpha linear; white without a base texture; then the detail
    combine (spec §2.9 note). float64 from here on."""
    base4 = np.asarray(texels.base, dtype=np.float64)
    if c.detail is not None and texels.detail is not None:
        base4 = detail_combine(c.detail, base4, texels.detail)
    return base4[:3], base4[3]


def tangent_normal_and_mask(c: ShaderConstants, texels: Texels, base: np.ndarray, base_alpha: np.ndarray,
                            normal_given: bool) -> tuple[np.ndarray | None, np.ndarray]:
    """§7 step 2: the tangent-space normal (None: (0, 0, 1), or not needed because the G-buffer
    gives N) and the Phong mask (spec §2.2)."""
    if c.fast or c.bamask:  # spec §1.2 / §2.2: flat normal, mask = base alpha
        normal_ts = None
        mask = base_alpha
    elif not c.skin and "bump" not in c.roles:  # spec §0: the plain, non-bump path binds no normal map
        normal_ts = None
        mask = texels.bump[3]
    else:  # 2 * bump - 1, not renormalised in tangent space (spec §2.2)
        normal_ts = None if normal_given else 2.0 * texels.bump[:3] - 1.0
        mask = texels.bump[3]
    if c.luminance_mask:  # spec §6 (later branches only): lerp(mask, luminance(base), ctrl)
        lum = 0.3 * base[0] + 0.59 * base[1] + 0.11 * base[2]
        mask = mask + (lum - mask) * c.luminance_mask
    return normal_ts, mask


def _binormal(px: Pixels) -> Vec:
    """spec §2.1: binormal = cross(N, S) * tangent.w, from the interpolated vectors."""
    if px.binormal is not None:
        return px.binormal
    assert px.vertex_normal is not None and px.tangent is not None and px.binormal_sign is not None
    (ix, iy, iz), (sx, sy, sz), w = px.vertex_normal, px.tangent, px.binormal_sign
    tx, ty, tz = iy * sz, iz * sx, ix * sy
    tx -= iz * sy
    ty -= ix * sz
    tz -= iy * sx
    if not (w == 1.0).all():  # times 1 changes nothing
        tx *= w
        ty *= w
        tz *= w
    return tx, ty, tz


def shading_normal(px: Pixels, normal_ts: np.ndarray | None) -> tuple[Vec, np.ndarray]:
    """§7 step 3: N = normalize(S n.x + T n.y + Nv n.z) (spec §2.2), or the G-buffer's N; and the
    mask of pixels without a direction. Fallback: the normalised vertex normal."""
    if px.normal is not None:
        normal, bad = normalize(px.normal)
    elif normal_ts is None:
        normal, bad = px.unit_vertex_normal
    else:
        if px.tangent is None or px.vertex_normal is None:
            raise ValueError("G-buffer: applying the normal map needs tangent and binormal_sign (spec §2.2)")
        if normal_ts.dtype != np.float64:
            normal_ts = normal_ts.astype(np.float64)  # exact; each component is used three times below
        t = _binormal(px)
        comps = []
        for s_, t_, i_ in zip(px.tangent, t, px.vertex_normal, strict=True):
            a = s_ * normal_ts[0]
            a += t_ * normal_ts[1]
            a += i_ * normal_ts[2]
            comps.append(a)
        normal, bad = normalize((comps[0], comps[1], comps[2]), in_place=True)
    if bad.any() and px.vertex_normal is not None:  # documented fallback 1: the vertex normal
        unit_vn, vbad = px.unit_vertex_normal
        normal = select(bad, unit_vn, normal)
        bad = bad & vbad
    return normal, bad


def view_vector(px: Pixels, eye: np.ndarray, normal: Vec, bad_normal: np.ndarray) -> tuple[Vec, Vec]:
    """§7 step 4: V = normalize(eye - P); returns (V, N). Fallbacks: a normal without a direction
    faces the camera; an eye on the surface gives V = N."""
    p = px.position
    view, bad_view = normalize((eye[0] - p[0], eye[1] - p[1], eye[2] - p[2]), in_place=True)
    if bad_normal.any():  # documented fallback 2: face the camera
        normal = select(bad_normal, view, normal)
        still = bad_normal & bad_view
        if still.any():
            nx, ny, nz = normal
            normal = (np.where(still, 0.0, nx), np.where(still, 0.0, ny), np.where(still, 1.0, nz))
    if bad_view.any():
        view = select(bad_view, normal, view)
    return view, normal


def reflect(normal: Vec, view: Vec, n_dot_v: np.ndarray) -> Vec:
    """§7 step 5: R = 2 N (N·V) - V, the reflected eye vector."""
    two_n_dot_v = n_dot_v * 2.0
    rx, ry, rz = normal[0] * two_n_dot_v, normal[1] * two_n_dot_v, normal[2] * two_n_dot_v
    rx -= view[0]
    ry -= view[1]
    rz -= view[2]
    return rx, ry, rz


def phong_exponent(c: ShaderConstants, exponent_sampler: Sampler | None, e: np.ndarray) -> float | np.ndarray:
    """§7 step 5b: the exponent k (spec §2.5): a constant, 1 + factor·e.r (MP) or 1 + 149·e.r."""
    kc = constant_exponent(c)
    if kc is not None:
        return kc
    uniform = exponent_sampler is None or exponent_sampler.constant is not None  # stand-in: one number
    r = float(e[0, 0]) if uniform else e[0]
    k = 1.0 + c.exp_factor * r if c.exp_source == "factor" and c.exp_factor != 0.0 else exponent_from_texel(r)
    return float(k) if np.ndim(k) == 0 else k  # a scalar pow is several times faster than a per-pixel one


def specular_tint(c: ShaderConstants, base: np.ndarray, e: np.ndarray) -> np.ndarray | None:
    """§7 step 5b: Tn = $phongtint, or the albedo tint lerp(1, base, e.g) (spec §2.6, base before
    $color); None (1) in FASTPATH (spec §1.2)."""
    if c.fast:
        return None
    if c.tint is not None:
        return c.tint[:, None]
    tint = base - 1.0
    tint *= e[1]
    tint += 1.0
    return tint


def ambient_cube(cube: np.ndarray, direction: Vec) -> np.ndarray:
    """spec §2.4: AmbientCube(direction), (3, n)."""
    return sample_components(cube, *direction)


def diffuse_light(c: ShaderConstants, n_dot_l: np.ndarray, attenuation: np.ndarray, colour: np.ndarray,
                  lightwarp: Sampler | None, lightwarp_rows: Rows | None, scratch: Scratch) -> np.ndarray:
    """spec §2.4: one local light's diffuse: half-Lambert h = saturate(0.5 N·L + 0.5) squared, or
    2·lightwarp(h) unsquared; Lambert saturate(N·L) without half-Lambert (spec §0, §6)."""
    if c.half_lambert:
        h = 0.5 * n_dot_l
        h += 0.5
        saturate(h)
    else:
        h = saturate(n_dot_l.copy())
    if lightwarp is not None:
        warp = lightwarp(h, rows=lightwarp_rows, scratch=scratch)
        lit = colour * (attenuation * 2.0)
        lit *= warp
        return lit
    if c.half_lambert:
        h *= h
    h *= attenuation
    return colour * h


def phong_lobe(l_dot_r: np.ndarray, k: float | np.ndarray, k_plain: bool) -> np.ndarray:
    """spec §2.7: pow(saturate(L·R), k); ``k_plain``: k >= 0 everywhere (no special case)."""
    return np.power(l_dot_r, k) if k_plain and np.ndim(k) else phong_pow(l_dot_r, k)


@dataclass(eq=False)
class Lighting:
    """spec §7 step 6: the sums over the ambient cube and the lights."""

    diffuse: np.ndarray  # (3, n)
    specular: np.ndarray | None  # (3, n); None off the skin path
    rim: np.ndarray | None  # (3, n); None without $rimlight


def lights_sum(c: ShaderConstants, surf: Surface, px: Pixels, lights: Sequence[Light], cube: np.ndarray,
               warps: tuple[Sampler | None, Sampler | None], scratch: Scratch) -> Lighting:
    """§7 step 6: ambient cube + up to 4 local lights: diffuse, Phong lobe and rim lobe
    (spec §2.4, §2.7, §2.10; the phong warp s·phongwarp(s, F) replaces the Fresnel mask)."""
    n = px.n
    lightwarp, phongwarp = warps
    diffuse = ambient_cube(cube, surf.normal)
    specular = rim = None
    # The warps' v does not depend on the light: their row lookups are made once per block.
    lightwarp_rows = lightwarp.rows(np.full(n, LIGHTWARP_V)) if lightwarp is not None else None
    warp_rows = phongwarp.rows(1.0 - surf.fresnel) if phongwarp is not None else None  # D3D v = F, Blender 1 - F
    k_plain = bool(np.all(surf.k >= 0.0))  # pow needs none of the documented special cases
    for light in lights:
        lx, ly, lz, att = light_vectors(light, *px.position)
        colour = np.asarray(light.color)[:, None]
        n_dot_l = dot(surf.normal, (lx, ly, lz))
        diffuse += diffuse_light(c, n_dot_l, att, colour, lightwarp, lightwarp_rows, scratch)
        if not c.skin:
            continue
        l_dot_r = saturate(dot(surf.reflected, (lx, ly, lz)))
        n_dot_l_att = saturate(n_dot_l)
        n_dot_l_att *= att
        lobe = phong_lobe(l_dot_r, surf.k, k_plain)
        spec = colour * (lobe * n_dot_l_att)
        if phongwarp is not None:  # spec §2.7: s * phongwarp(u = s, v = F).rgb
            spec *= phongwarp(lobe, rows=warp_rows, scratch=scratch)
        specular = accumulate(specular, spec)
        if c.rim_on:  # spec §2.10: the rim lobe with kr, no warp
            rim_lobe = phong_pow(l_dot_r, c.rim_exponent)
            rim_lobe *= n_dot_l_att
            rim = accumulate(rim, colour * rim_lobe)
    if c.skin and specular is None:
        specular = np.zeros((3, n))
        rim = np.zeros((3, n)) if c.rim_on else None
    return Lighting(diffuse, specular, rim)


def envmap_term(c: ShaderConstants, surf: Surface, env_cube: EnvCube, scratch: Scratch) -> np.ndarray:
    """§7 step 7: envmap(R) · mask · lerp(1, F, $envmapfresnel) · scale · $envmaptint; the mask is
    taken before Fresnel (spec §2.11), inverted by $invertphongmask (spec §5)."""
    assert c.env is not None
    a = surf.base_alpha
    if c.selfillum is not None and c.selfillum.fresnel:
        mask = a + (c.invert - a) * c.env.nmae
    else:
        mask = a + (surf.mask - a) * c.env.nmae
    mask = mask + (1.0 - 2.0 * mask) * c.invert
    fresnel = surf.fresnel - 1.0
    fresnel *= c.env.fresnel
    fresnel += 1.0
    weight = c.env.scale * fresnel
    weight *= mask
    env = sample_cube_texels(env_cube, *surf.reflected, scratch)
    env = env * weight  # float32 texels times float64: the float64 product
    env *= c.env.tint[:, None]
    return env


def fresnel_mask(c: ShaderConstants, surf: Surface, specular: np.ndarray, phong_warped: bool) -> None:
    """§7 step 8: specular *= mask · F · $phongboost (without F under a phong warp, spec §2.7); in place."""
    mask = surf.mask if phong_warped else surf.mask * surf.fresnel
    specular *= mask * c.boost


def albedo(c: ShaderConstants, base: np.ndarray, base_alpha: np.ndarray) -> np.ndarray:
    """§7 step 9: base · $color, or $blendtintbybasealpha's lerp (spec §2.8)."""
    m = c.color[:, None]
    if c.blendtint:
        return base + ((base * m + (m - base * m) * c.blend_over) - base) * base_alpha
    return base * m


def selfillum(c: ShaderConstants, surf: Surface, px: Pixels, texels: Texels, diffuse: np.ndarray,
              albedo_rgb: np.ndarray) -> np.ndarray:
    """§7 step 9, spec §2.9: lerp(diffuse, $selfillumtint · albedo, mask), the mask the base
    alpha or the $selfillummask texture, or the $selfillumfresnel term; then max(·, 0)."""
    si = c.selfillum
    assert si is not None
    a = surf.base_alpha
    if si.fresnel:
        mn, mx, ex = si.min_max_exp
        bias = mn / mx if mx != 0.0 else 0.0
        scale = 1.0 - bias
        u = px.unit_vertex_normal[0] if px.vertex_normal is not None else surf.normal
        s_fr = phong_pow(np.clip(dot(u, surf.view), 0.0, 1.0), ex) * scale + bias
        target = si.tint[:, None] * albedo_rgb * mx
        lit = diffuse + (target - diffuse) * (a * np.clip(s_fr, 0.0, 1.0))
    else:
        m = texels.selfillummask if texels.selfillummask is not None else a
        lit = diffuse + (si.tint[:, None] * albedo_rgb - diffuse) * m
    return np.maximum(lit, 0.0)


def rim_term(c: ShaderConstants, surf: Surface, cube: np.ndarray, specular: np.ndarray,
             rim: np.ndarray) -> np.ndarray:
    """§7 step 10, spec §2.10: max(specular, rim · F4 · mask) + AmbientCube(V) · F4 · mask ·
    saturate(N.z) · $rimlightboost; mask = lerp(1, e.a, $rimmask). A new array."""
    rim_mask = 1.0 + (surf.exponent_texel[3] - 1.0) * c.rim_ctl
    rim_weight = rim_mask * fresnel4(surf.n_dot_v)
    ambient_v = ambient_cube(cube, surf.view)
    gate = saturate(rim_weight * surf.normal[2])
    gate *= c.rim_boost
    ambient_v *= gate
    rim *= rim_weight
    out = np.maximum(specular, rim)
    out += ambient_v
    return out


def shader_alpha(c: ShaderConstants, base_alpha: np.ndarray, n: int) -> np.ndarray:
    """§7 step 11: alpha = M.a with self-illumination or $blendtintbybasealpha, else
    lerp(base.a · M.a, M.a, bamask) (base alpha is opacity unless $basemapalphaphongmask)."""
    if c.selfillum is not None or c.blendtint:
        alpha = np.full(n, c.alpha)
    else:
        alpha = base_alpha * c.alpha + (c.alpha - base_alpha * c.alpha) * c.bamask
    return np.broadcast_to(alpha, (n,))


def output_alpha(c: ShaderConstants, base_alpha: np.ndarray, n: int) -> np.ndarray:
    """The pixel's alpha after the render state: the shader's alpha where the framebuffer blends
    with it, else 1 (opaque); 0 where $alphatest discards (shader alpha < $alphatestreference, the
    D3D9 GEQUAL alpha test on the shader's output). See model_constants.alpha_blends."""
    a = shader_alpha(c, base_alpha, n)
    alpha = a if c.alpha_blend else np.ones(n)
    if c.alpha_test_reference is not None:
        alpha = np.where(a >= c.alpha_test_reference, alpha, 0.0)
    return alpha


@dataclass(frozen=True, eq=False)
class Bound:
    """What one evaluation binds: the constants, the samplers, the lights and cubes."""

    c: ShaderConstants
    samplers: Mapping[str, Sampler]  # role -> sampler of every bound texture but the envmap
    uv_samplers: Sequence[Sampler]  # those read at the G-buffer UV, merged where they share a lattice
    eye: np.ndarray
    lights: Sequence[Light]
    cube: np.ndarray  # (6, 3) ambient cube
    env_cube: EnvCube | None


def surface(b: Bound, px: Pixels, texels: Texels) -> Surface:
    """spec §7 steps 1-5 of one block."""
    c = b.c
    base, base_alpha = base_colour(c, texels)  # step 1 (+ detail)
    normal_ts, mask = tangent_normal_and_mask(c, texels, base, base_alpha, px.normal is not None)  # step 2
    normal, bad = shading_normal(px, normal_ts)  # step 3
    view, normal = view_vector(px, b.eye, normal, bad)  # step 4
    n_dot_v = dot(normal, view)
    e = texels.exponent  # step 5b
    exponent_sampler = b.samplers.get("exponent") if needs_exponent_texture(c) else None
    return Surface(base=base, base_alpha=base_alpha, mask=mask, normal=normal, view=view, n_dot_v=n_dot_v,
                   fresnel=fresnel_ranges(n_dot_v, c.ranges), reflected=reflect(normal, view, n_dot_v),
                   exponent_texel=e, k=phong_exponent(c, exponent_sampler, e), tint=specular_tint(c, base, e))


@dataclass(frozen=True, eq=False)
class BlockOutput:
    rgb: np.ndarray  # (3, n)
    alpha: np.ndarray  # (n,)
    normal: Vec
    terms: dict[str, np.ndarray] | None  # TERMS, each (3, n)


def shade_block(b: Bound, px: Pixels, want_terms: bool, scratch: Scratch) -> BlockOutput:
    """spec §7 on one block of pixels."""
    c = b.c
    texels = read_texels(b.uv_samplers, px.uv, scratch)
    if c.detail is not None:
        uv_d = detail_uv(px.uv, c.detail.scale)
        texels = replace(texels, detail=b.samplers["detail"](uv_d[:, 0], uv_d[:, 1], scratch=scratch))
    surf = surface(b, px, texels)
    lightwarp = b.samplers.get("lightwarp")
    phongwarp = b.samplers.get("phongwarp") if c.skin else None
    lit = lights_sum(c, surf, px, b.lights, b.cube, (lightwarp, phongwarp), scratch)  # step 6
    env = None
    if c.env is not None and b.env_cube is not None:  # step 7
        env = envmap_term(c, surf, b.env_cube, scratch)
    if lit.specular is not None:  # step 8
        fresnel_mask(c, surf, lit.specular, phongwarp is not None)
    albedo_rgb = albedo(c, surf.base, surf.base_alpha)  # step 9
    diffuse = lit.diffuse
    diffuse *= albedo_rgb
    lit_diffuse = diffuse if c.selfillum is None else selfillum(c, surf, px, texels, diffuse, albedo_rgb)
    if c.detail is not None and texels.detail is not None:
        lit_diffuse = detail_post_lighting(c.detail, lit_diffuse, texels.detail)
    specular = lit.specular  # step 10
    if lit.rim is not None and specular is not None:
        specular = rim_term(c, surf, b.cube, specular, lit.rim)
    rgb = lit_diffuse.copy() if want_terms else lit_diffuse  # step 11
    tinted = None
    if specular is not None:
        tinted = specular if surf.tint is None else specular * surf.tint
        rgb += tinted
    if env is not None:
        rgb += env
    terms = None
    if want_terms:
        zero = np.zeros((3, px.n))
        spec_only = None
        if lit.specular is not None:
            spec_only = lit.specular if surf.tint is None else lit.specular * surf.tint
        terms = {"diffuse": diffuse, "selfillum": lit_diffuse - diffuse,
                 "specular": zero if spec_only is None else spec_only,
                 "rim": zero if tinted is None or spec_only is None else tinted - spec_only,
                 "envmap": zero if env is None else env}
    return BlockOutput(rgb, output_alpha(c, surf.base_alpha, px.n), surf.normal, terms)


def _bind(material: SourceMaterial, textures: Mapping[str, Texture], camera_position: Sequence[float],
          lights: Sequence[Light], ambient: AmbientCube | np.ndarray, envmap: EnvCube | None,
          warnings: list[str]) -> Bound:
    """Check the scene, make textures finite, prepare the samplers and the envmap cube."""
    if len(lights) > MAX_LIGHTS:
        raise ValueError(f"{len(lights)} lights: the skin shader takes at most {MAX_LIGHTS} (spec §3 NUM_LIGHTS);"
                         " fold the rest into the ambient cube")
    eye = np.asarray(camera_position, dtype=np.float64)
    if eye.shape != (3,) or not np.isfinite(eye).all():
        raise ValueError(f"camera position: expected 3 finite numbers, got {camera_position!r}")
    tex = {role: finite_texture(t) for role, t in textures.items() if t is not None}
    c = shader_constants(material, tex)
    warnings.extend(c.warnings)
    # Tables on first use: textures read through a shared sampler need none of their own.
    if c.detail is not None:  # spec §2.14: detail raw for mod2x (mode 0), sRGB otherwise
        tex["detail"] = replace(tex["detail"], colour_space="raw" if c.detail.blend_mode == 0 else "sRGB")
    samplers = {role: Sampler(t, channels=4 if role in ("base", "bump", "exponent", "detail") else 3, tables=False)
                for role, t in tex.items() if role in c.roles and role != "envmap"}
    uv_samplers = shared_samplers({role: samplers[role] for role in samplers if role in uv_lookups(c)})
    env_cube = envmap
    if c.env is not None and env_cube is None:
        env_cube = envmap_from_textures(tex)
        if env_cube is None:
            warnings.append(f"{material.path}: no envmap cube given; the envmap term is 0")
    if env_cube is not None and not callable(env_cube):
        env_cube = prepare_cube(env_cube)  # once, not per block
    return Bound(c, samplers, uv_samplers, eye, lights, as_cube_array(ambient), env_cube)


def _pixels(flat: Mapping[str, np.ndarray], sel: slice | np.ndarray) -> Pixels:
    """One block's inputs; components are strided views of the (n, 3) rows (no big copies)."""

    def vec(name: str) -> Vec | None:
        if name not in flat:
            return None
        a = gather_rows(flat[name], sel)
        return a[:, 0], a[:, 1], a[:, 2]

    position = vec("position")
    assert position is not None
    sign = gather_rows(flat["binormal_sign"], sel)[:, 0] if "binormal_sign" in flat else None
    return Pixels(position=position, uv=gather_rows(flat["uv"], sel), normal=vec("normal"),
                  vertex_normal=vec("vertex_normal"), tangent=vec("tangent"), binormal=vec("binormal"),
                  binormal_sign=sign)


def evaluate(
    material: SourceMaterial,
    textures: Mapping[str, Texture],
    gbuffer: GBuffer,
    camera_position: Sequence[float],
    lights: Sequence[Light],
    ambient_cube: AmbientCube | np.ndarray,
    envmap: EnvCube | None = None,
    terms: bool = False,
) -> ModelResult:
    """Shade every covered G-buffer pixel as the engine's skin shader would (spec §7).

    ``textures`` maps roles (base, bump, exponent, lightwarp, phongwarp, selfillummask, envmap)
    to decoded textures as stored (base sRGB-encoded, others raw); a role the material has no
    slot for is not bound. ``envmap``: see :func:`sample_cube`; without it, an "envmap" texture
    with 6 frames is used as the cube, else the envmap term is 0 (with a warning).
    Returns linear RGB before LINEAR_LIGHT_SCALE, fog and the LDR clamp (spec §7 step 12).
    """
    if shader_model(material.shader) == "unlitgeneric":  # its own terms (core/unlit.py), and the
        from .unlit import evaluate as evaluate_unlit  # fallback of every shader not modelled

        return evaluate_unlit(material, textures, gbuffer, camera_position, envmap=envmap, terms=terms)
    warnings: list[str] = []
    bound = _bind(material, textures, camera_position, lights, ambient_cube, envmap, warnings)
    shape = gbuffer.shape
    flat = flatten(gbuffer)
    count = flat["position"].shape[0]
    covered = covered_pixels(gbuffer, flat, warnings)
    every, selections = blocks(covered, CHUNK)
    blank = np.empty if every else np.zeros  # every pixel is written, or the rest stays 0
    rgb, alpha, normal = blank((count, 3)), blank(count), blank((count, 3))
    term_arrays = {name: blank((count, 3)) for name in TERMS} if terms else None
    scratch = Scratch()
    for sel in selections:
        block = shade_block(bound, _pixels(flat, sel), terms, scratch)
        alpha[sel] = block.alpha
        scatter_rows(rgb, sel, block.rgb, scratch)
        scatter_rows(normal, sel, block.normal, scratch)
        if term_arrays is not None and block.terms is not None:
            for name in TERMS:
                scatter_rows(term_arrays[name], sel, block.terms[name], scratch)
    return ModelResult(
        rgb=rgb.reshape(shape + (3,)),
        alpha=alpha.reshape(shape),
        terms=None if term_arrays is None else {k: v.reshape(shape + (3,)) for k, v in term_arrays.items()},
        normal=normal.reshape(shape + (3,)),
        coverage=covered.reshape(shape),
        warnings=tuple(warnings),
        additive=bound.c.additive,
    )
