"""The analytic engine model: the SDK 2013 skin (VertexLitGeneric Phong) pixel shader in numpy.

``evaluate`` follows spec §7 step by step (each step is marked ``# §7 step N``) on a G-buffer
and returns linear RGB, alpha and, on request, each term. It is the ground truth every render is
judged against, so it is float64 wherever precision matters (a 1e4 exponent loses the highlight
in float32): geometry, lights, Fresnel, the lobes and every sum.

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
* Textures are filtered as stored, in float32 (texel lerp), with coordinates and weights found in
  float64. A texel combined only with constants stays float32 (numpy keeps float32 for a Python
  float operand: 2·bump − 1, the albedo tint lerp(1, base, e.g), the rim mask, 1 + factor·e.r,
  mask·boost under a phong warp); its rounding (~6e-8) is far below the texel's own 1/255 step,
  and the first product with a float64 term (a light, N·L, the ambient cube) is float64.
* A zero-length shading normal (a bad normal map texel such as (128,128,128)): the engine's
  normalize gives NaN; the model falls back to the normalised interpolated vertex normal, then to
  V. A zero-length eye vector (camera on the surface) falls back to V = N.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .ambient_cube import AmbientCube, as_cube_array, sample_components
from .lights import Light, light_vectors
from .params import SourceMaterial
from .texture import Texture

FLT_MAX = float(np.finfo(np.float32).max)
MAX_LIGHTS = 4  # spec §3: NUM_LIGHTS 0..4
# spec §1.1: missing $bumpmap binds the flat normal (127, 127, 255), alpha 1; white elsewhere.
FLAT_BUMP = (127.0 / 255.0, 127.0 / 255.0, 1.0, 1.0)
WHITE = (1.0, 1.0, 1.0, 1.0)
LIGHTWARP_V = 0.5  # spec Q9: tex1D on a 2D light warp; we read its middle row
ZERO_LENGTH = 1e-12  # a vector shorter than this has no direction (numerics, not engine)
TERMS = ("diffuse", "specular", "rim", "envmap", "selfillum")
CHUNK = 16384  # pixels per block: keeps the temporaries in cache

EnvCube = Sequence[np.ndarray] | Callable[[np.ndarray], np.ndarray]


# --- colour and scalar helpers --------------------------------------------------------------------


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """spec §2.14: base textures are read through the sampler's sRGB decode (piecewise curve,
    spec Q5)."""
    return _srgb_to_linear_in_place(np.array(c, dtype=np.float64))


def _srgb_to_linear_in_place(c: np.ndarray) -> np.ndarray:
    """:func:`srgb_to_linear` of a float64 array, written over it."""
    linear = c / 12.92
    low = c <= 0.04045
    np.maximum(c, 0.04045, out=c)
    c += 0.055
    c /= 1.055
    np.power(c, 2.4, out=c)
    np.copyto(c, linear, where=low)
    return c


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """spec §2.12: the framebuffer write's sRGB encode (for display; the model returns linear)."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.maximum(c, 0.0031308) ** (1.0 / 2.4) - 0.055)


def to_display(rgb: np.ndarray, linear_light_scale: float = 1.0) -> np.ndarray:
    """spec §7 step 12 without fog: sRGB of the LDR-clamped colour."""
    return linear_to_srgb(np.clip(np.asarray(rgb) * linear_light_scale, 0.0, 1.0))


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


def exponent_from_texel(r: np.ndarray) -> np.ndarray:
    """spec §2.5: k = 1 + 149 * R of the exponent texture (raw, 0..1): texel 0 -> 1, 255 -> 150."""
    return 1.0 + 149.0 * np.asarray(r, dtype=np.float64)


SQUARING_MAX = 64  # integer exponents up to this are powered by squaring (a few ulp, ~3x faster)


def _power_by_squaring(base: np.ndarray, k: int) -> np.ndarray:
    """base**k for an integer 1 <= k <= SQUARING_MAX by repeated squaring (within ~2 log2(k) ulp of
    np.power, e.g. the default rim exponent 4 is two multiplications); a new array."""
    result = None
    square = base
    while True:
        if k & 1:
            if result is None:
                result = square.copy() if square is base else square
            else:
                np.multiply(result, square, out=result)
        k >>= 1
        if not k:
            return result
        square = square * square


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
    if not (k < 0.0).any():
        return s
    return np.where((k < 0.0) & (base <= 0.0), 0.0, np.minimum(s, FLT_MAX))


def _finite(value: float, default: float, name: str, warnings: list[str]) -> float:
    value = float(value)
    if math.isfinite(value):
        return value
    if math.isnan(value):
        warnings.append(f"{name} is NaN; using its runtime default {default}")
        return float(default)
    warnings.append(f"{name} is {value}; using {math.copysign(FLT_MAX, value):.7g} (FLT_MAX)")
    return math.copysign(FLT_MAX, value)


def _finite3(value: Sequence[float], default: Sequence[float], name: str, warnings: list[str]) -> np.ndarray:
    pairs = enumerate(zip(value, default, strict=True))
    return np.array([_finite(v, d, f"{name}[{i}]", warnings) for i, (v, d) in pairs])


# --- inputs and outputs ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GBuffer:
    """Per-pixel inputs, arrays of any leading shape (H, W) or (n,), world space, float.

    Either ``normal`` (the final, normalised shading normal the render's node group used) or
    ``vertex_normal`` + ``tangent`` + ``binormal_sign`` (interpolated per-vertex vectors, *not*
    renormalised, spec §2.1; the model applies the normal map itself, spec §2.2). ``binormal``
    may be given instead of the sign (then used as is). ``uv`` follows Blender (v = 0 at the
    bottom). ``coverage`` > 0.5 marks pixels to shade; others get rgb 0, alpha 0.
    """

    position: np.ndarray
    uv: np.ndarray
    normal: np.ndarray | None = None
    vertex_normal: np.ndarray | None = None
    tangent: np.ndarray | None = None
    binormal_sign: np.ndarray | float | None = None
    binormal: np.ndarray | None = None
    coverage: np.ndarray | None = None

    def __post_init__(self) -> None:
        pos = np.asarray(self.position, dtype=np.float64)
        if pos.ndim < 1 or pos.shape[-1] != 3:
            raise ValueError(f"G-buffer position: expected (..., 3), got {pos.shape}")
        shape = pos.shape[:-1]
        object.__setattr__(self, "position", pos)

        def check(name: str, last: int | None) -> None:
            value = getattr(self, name)
            if value is None:
                return
            arr = np.asarray(value, dtype=np.float64)
            want = shape + ((last,) if last else ())
            if last is None and arr.ndim == 0:
                arr = np.full(shape, float(arr))
            if arr.shape != want:
                raise ValueError(f"G-buffer {name}: expected shape {want}, got {arr.shape}")
            object.__setattr__(self, name, arr)

        check("uv", 2)
        for name in ("normal", "vertex_normal", "tangent", "binormal"):
            check(name, 3)
        check("binormal_sign", None)
        check("coverage", None)
        if self.normal is None and self.vertex_normal is None:
            raise ValueError("G-buffer: needs either normal or vertex_normal (+ tangent, binormal_sign)")

    @property
    def shape(self) -> tuple[int, ...]:
        return self.position.shape[:-1]

    def has_tangent_frame(self) -> bool:
        return (self.vertex_normal is not None and self.tangent is not None
                and (self.binormal is not None or self.binormal_sign is not None))


@dataclass(frozen=True, eq=False)
class ModelResult:
    rgb: np.ndarray  # (..., 3) linear float64, before LINEAR_LIGHT_SCALE, fog and the LDR clamp
    alpha: np.ndarray  # (...)
    terms: Mapping[str, np.ndarray] | None = None  # TERMS, each (..., 3); they sum to rgb
    normal: np.ndarray | None = None  # (..., 3) the shading normal N used (spec §7 step 3)
    coverage: np.ndarray | None = None  # (...) bool: pixels that were shaded
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class ShaderConstants:
    """spec §7 "constants resolved on the CPU", taken from a SourceMaterial and made finite."""

    skin: bool
    fast: bool
    bamask: float
    invert: float
    boost: float
    ranges: tuple[float, float, float]
    exp_source: str
    exp_value: float
    exp_factor: float
    tint: np.ndarray | None  # None: albedo tint lerp(1, base, e.g)
    half_lambert: bool
    luminance_mask: float
    rim_on: bool
    rim_exponent: float
    rim_boost: float
    rim_ctl: float
    env: dict[str, Any] | None
    selfillum: dict[str, Any] | None
    blendtint: bool
    blend_over: float
    color: np.ndarray
    alpha: float
    roles: frozenset[str]
    warnings: tuple[str, ...] = field(default=())


def shader_constants(material: SourceMaterial, textures: Mapping[str, Texture]) -> ShaderConstants:
    """The constants the shader runs with; a combo needs both the material's slot and a texture."""
    w: list[str] = []
    roles = set()
    for role in material.textures:
        if role in textures:
            roles.add(role)
        elif role in ("lightwarp", "phongwarp", "selfillummask", "detail"):
            w.append(f"{material.path}: no texture given for ${role}; that combo is left out")
        elif role != "envmap":
            w.append(f"{material.path}: no texture given for '{role}'; using the engine's stand-in")
    if "detail" in roles:
        w.append(f"{material.path}: detail textures are not modelled (spec §2.9 note); ignored")
        roles.discard("detail")
    fast = bool(material.fastpath)
    boost = _finite(material.boost, 1.0, "$phongboost", w)
    ranges = tuple(float(v) for v in _finite3(material.fresnel_ranges, (0.0, 0.5, 1.0), "$phongfresnelranges", w))
    ex = material.exponent
    exp_source = ex.source
    if exp_source in ("texture", "factor"):
        exp_value = 150.0  # unused: k comes from the texture (white stand-in -> 150) or the factor
    elif math.isnan(ex.value):
        # C++ (spec §1.1): only a value > 0 counts, and NaN > 0 is false -> c11.w = -1 (texture, or 0
        # in FASTPATH); the model follows the same comparison.
        w.append("$phongexponent is NaN; treated as undefined (exponent texture)")
        exp_source, exp_value = ("fastpath", 0.0) if fast else ("texture", 150.0)
    else:
        exp_value = _finite(ex.value, 150.0, "$phongexponent", w)
    exp_factor = _finite(ex.factor, 0.0, "$phongexponentfactor", w)
    tint = None
    if material.tint is not None:
        tint = _finite3(material.tint, (1.0, 1.0, 1.0), "$phongtint", w)
        if tint[0] < 0.0:  # spec §2.6: the shader tests c26.r >= 0; negative r selects the albedo tint
            tint = None
    rim = material.rim
    rim_on = bool(rim.enabled) and material.phong
    env = None
    if material.envmap is not None:
        e = material.envmap
        env = {
            "tint": _finite3(e.tint, (1.0, 1.0, 1.0), "$envmaptint", w),
            "fresnel": _finite(e.fresnel, 0.0, "$envmapfresnel", w),
            "nmae": 1.0 if e.normalmap_alpha_mask else 0.0,
            "scale": _finite(e.scale, 1.0, "ENV_MAP_SCALE", w),
        }
    selfillum = None
    if material.selfillum is not None:
        s = material.selfillum
        selfillum = {
            "tint": _finite3(s.tint, (1.0, 1.0, 1.0), "$selfillumtint", w),
            "fresnel": bool(s.fresnel),
            "minmaxexp": _finite3(s.fresnel_min_max_exp, (0.0, 1.0, 1.0), "$selfillumfresnelminmaxexp", w),
        }
    if not material.phong:
        w.append(f"{material.path}: $phong does not run the skin path (spec §0); specular and rim are off")
    return ShaderConstants(
        skin=bool(material.phong),
        fast=fast,
        bamask=1.0 if material.basemap_alpha_phong_mask else 0.0,
        invert=1.0 if material.invert_phong_mask else 0.0,
        boost=boost,
        ranges=ranges,  # type: ignore[arg-type]
        exp_source=exp_source,
        exp_value=exp_value,
        exp_factor=exp_factor,
        tint=tint,
        half_lambert=bool(material.half_lambert),
        luminance_mask=_finite(material.luminance_phong_mask, 0.0, "$basemapluminancephongmask", w),
        rim_on=rim_on,
        rim_exponent=max(_finite(rim.exponent, 4.0, "$rimlightexponent", w), 1.0),  # spec §1.1 max(v, 1)
        rim_boost=_finite(rim.boost, 1.0, "$rimlightboost", w),
        rim_ctl=0.0 if fast else _finite(rim.mask, 0.0, "$rimmask", w),  # spec §1.2: fastpath rim mask 0
        env=env,
        selfillum=selfillum,
        blendtint=bool(material.blend_tint_by_base_alpha),
        blend_over=_finite(material.blend_tint_color_over_base, 0.0, "$blendtintcoloroverbase", w),
        color=_finite3(material.color, (1.0, 1.0, 1.0), "$color", w),
        alpha=min(max(_finite(material.alpha, 1.0, "$alpha", w), 0.0), 1.0),
        roles=frozenset(roles),
        warnings=tuple(w),
    )


def constant_exponent(c: ShaderConstants) -> float | None:
    """k when it does not depend on the exponent texture (spec §2.5), else None."""
    if c.fast:
        # spec §1.2: k = max(c11.w, 0); c11.w = $phongexponent if > 0, the factor (MP) if set, else -1
        if c.exp_source in ("fastpath", "constant"):
            return max(c.exp_value, 0.0)
        if c.exp_source == "factor":
            return max(c.exp_factor, 0.0)
        return 0.0
    if c.exp_source == "constant" or (c.exp_source == "fastpath" and c.exp_value > 0.0):
        return c.exp_value
    return None


# --- texture access --------------------------------------------------------------------------------


TEXEL_MAX = 1e30  # texels are kept within ±1e30 so the float32 bilinear filter cannot overflow


def _finite_texture(tex: Texture) -> Texture:
    """NaN texels -> 0, others clamped to ±TEXEL_MAX (±inf included); a copy only when needed."""
    px = tex.pixels
    if np.isfinite(px).all() and np.abs(px).max(initial=0.0) <= TEXEL_MAX:
        return tex
    px = np.clip(np.nan_to_num(px, nan=0.0, posinf=TEXEL_MAX, neginf=-TEXEL_MAX), -TEXEL_MAX, TEXEL_MAX)
    return replace(tex, pixels=px.astype(np.float32))


class _Scratch:
    """Buffers reused from block to block for a lookup's big temporaries: a fresh allocation of a
    few hundred KB is often fresh pages from the kernel (page faults), every block again."""

    def __init__(self) -> None:
        self._buffers: dict[tuple[object, ...], np.ndarray] = {}

    def get(self, key: tuple[object, ...], shape: tuple[int, ...], dtype: Any) -> np.ndarray:
        size = math.prod(shape)
        buf = self._buffers.get(key)
        if buf is None or buf.size < size:
            buf = self._buffers[key] = np.empty(size, dtype=dtype)
        return buf[:size].reshape(shape)


class _Sampler:
    """``texture.sample`` (bilinear, texel centres at (i + 0.5)/size, repeat or clamp per the VTF
    flags, Blender UV with v up) prepared once per texture; same values, several times faster.

    Every texel the filter can start at is stored with its step to the right-hand neighbour,
    t[x] and t[x+1] - t[x] in float32, in two tables of one row per start texel: a bilinear
    lookup is then two row gathers from each (top and bottom) and the texel lerp
    t[x] + (t[x+1] - t[x]) * fx rounds exactly as when the neighbours are fetched one by one.
    Clamped axes get a copy of the edge texel on both sides, so the start index
    clip(x + 1, 0, w) needs no special case at the borders.

    Textures on the same lattice (size and clamp flags) read at the same UVs share one sampler
    (:meth:`shared`): their channels side by side in one row, so one coordinate computation and
    one set of gathers serve them all (random UVs make the gathers memory-bound: fewer, longer
    rows touch fewer cache lines); each texture's values are the same float32 numbers.
    """

    def __init__(self, tex: Texture, frame: int = 0, channels: int = 4, tables: bool = True) -> None:
        """``tables=False`` defers the tables to the first lookup (a texture only read through a
        shared sampler never needs its own)."""
        self._image = np.asarray(tex.pixels[frame % tex.frames][..., :channels], dtype=np.float32)
        self.h, self.w = int(self._image.shape[0]), int(self._image.shape[1])
        self.channels = channels
        self.clamp_s, self.clamp_t = tex.clamp_s, tex.clamp_t
        self.colour_space = tex.colour_space
        self.constant = self._image[0, 0].astype(np.float64) if self.h == self.w == 1 else None
        # start index j = clip(x + 1, 0, w) into [t0, t0 .. t(w-1), t(w-1)] when clamped, else x mod w
        self.row_w = self.w + 1 if self.clamp_s else self.w
        self.texels: np.ndarray | None = None
        self.steps: np.ndarray | None = None
        self.members: tuple[tuple[str, int, int], ...] = (("", 0, channels),)  # (role, first channel, channels)
        if tables:
            self._build()

    def _build(self) -> None:
        width = max(self.channels, 4)  # 16-byte rows: one of np.take's fast copies
        self.texels = np.zeros((self.h * self.row_w, width), dtype=np.float32)
        self.steps = np.zeros_like(self.texels)
        self._write(self.texels, self.steps, 0)

    def _write(self, texels: np.ndarray, steps: np.ndarray, first: int) -> None:
        """This texture's texels and steps into columns first.. of the tables."""
        img, channels = self._image, self.channels
        if self.clamp_s:  # a copy of the edge texel on both sides
            padded = np.concatenate([img[:, :1], img, img[:, -1:]], axis=1)
            left, right = padded[:, :-1], padded[:, 1:]
        else:  # the neighbour wraps
            left, right = img, np.roll(img, -1, axis=1)
        texels[:, first:first + channels] = left.reshape(-1, channels)
        steps[:, first:first + channels] = (right - left).reshape(-1, channels)

    def lattice(self) -> tuple[int, int, bool, bool] | None:
        """What decides the texel coordinates of a lookup; None for a constant."""
        return None if self.constant is not None else (self.h, self.w, bool(self.clamp_s), bool(self.clamp_t))

    @classmethod
    def shared(cls, samplers: Mapping[str, _Sampler]) -> _Sampler:
        """One sampler for several on the same :meth:`lattice`: their channels side by side."""
        first = next(iter(samplers.values()))
        if any(s.lattice() != first.lattice() or s.lattice() is None for s in samplers.values()):
            raise ValueError("shared sampler: the textures must be on one lattice")
        joint = copy.copy(first)
        members, start = [], 0
        for role, s in samplers.items():
            members.append((role, start, s.channels))
            start += s.channels
        joint.members = tuple(members)
        joint.channels = start
        # Written straight from the images: the members need no tables of their own.
        joint.texels = np.empty((first.h * first.row_w, start), dtype=np.float32)
        joint.steps = np.empty_like(joint.texels)
        for (_, at, _), s in zip(members, samplers.values(), strict=True):
            s._write(joint.texels, joint.steps, at)
        return joint

    @staticmethod
    def _wrap(i: np.ndarray, n: int, clamp: bool) -> np.ndarray:
        if clamp:
            return np.clip(i, 0, n - 1)
        return np.bitwise_and(i, n - 1) if n & (n - 1) == 0 else np.mod(i, n)

    def rows(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The v half of a lookup (top and bottom row offsets, weight), to share between lookups
        at the same v (the phong warp's v = 1 - F is the same for every light); None for 1 row."""
        if self.h == 1 or self.constant is not None:
            return None
        # Reduce huge coordinates first (indices are int64).
        if not np.abs(v).max(initial=0.0) < 1e9:
            v = np.clip(v, -1.0, 2.0) if self.clamp_t else v - np.floor(v)
        y = 1.0 - v
        y *= self.h
        y -= 0.5
        y0 = np.floor(y)
        y -= y0
        fy = y.astype(np.float32)
        yi = y0.astype(np.int64)
        ya = self._wrap(yi, self.h, self.clamp_t)
        ya *= self.row_w
        yi += 1
        yb = self._wrap(yi, self.h, self.clamp_t)
        yb *= self.row_w
        return ya, yb, fy

    def columns(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The u half of a lookup: start texel index in a row, weight."""
        # Reduce huge coordinates first (a capped lobe can reach FLT_MAX; indices are int64).
        if not np.abs(u).max(initial=0.0) < 1e9:
            u = np.clip(u, -1.0, 2.0) if self.clamp_s else u - np.floor(u)
        x = u * self.w
        x -= 0.5
        x0 = np.floor(x)
        x -= x0
        fx = x.astype(np.float32)
        xi = x0.astype(np.int64)
        if self.clamp_s:
            xi += 1
            return np.clip(xi, 0, self.w, out=xi), fx
        return self._wrap(xi, self.w, False), fx

    def __call__(self, u: np.ndarray, v: np.ndarray | None = None,
                 rows: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                 offset: np.ndarray | int = 0, scratch: _Scratch | None = None) -> np.ndarray:
        """Texels (channels, n) float32 at Blender UVs; ``rows`` from :meth:`rows` replaces ``v``;
        ``offset`` (table rows) picks an image among several stacked in one table (cube faces)."""
        if self.constant is not None:
            return np.broadcast_to(self.constant[:, None], (self.channels, np.shape(u)[0]))
        if self.texels is None:
            self._build()
        xj, fx = self.columns(u)
        if rows is None and self.h > 1:
            rows = self.rows(v)
        if np.ndim(offset) or offset:
            xj += offset
        n = xj.shape[0]
        if rows is None:  # a 1-row strip (light warps): one gather
            index = xj
        else:
            ya, yb, fy = rows
            index = np.empty(2 * n, dtype=np.int64)
            np.add(ya, xj, out=index[:n])
            np.add(yb, xj, out=index[n:])
        # Gathered texel-major into reused buffers (np.take copies whole rows), lerped as long flat
        # arrays (each weight repeated per channel), made channel-major once at the end.
        width = self.texels.shape[1]
        scratch = scratch or _Scratch()
        texel = scratch.get((id(self), "texel"), (index.shape[0], width), np.float32)
        step = scratch.get((id(self), "step"), (index.shape[0], width), np.float32)
        np.take(self.texels, index, axis=0, out=texel, mode="clip")  # indices are in range
        np.take(self.steps, index, axis=0, out=step, mode="clip")
        texel = texel.reshape(-1, n * width)
        step = step.reshape(-1, n * width)
        step *= np.repeat(fx, width)
        step += texel
        if rows is None:
            lerped = step[0]
        else:
            lerped = np.subtract(step[1], step[0], out=texel[0])
            lerped *= np.repeat(fy, width)
            lerped += step[0]
        return np.ascontiguousarray(lerped.reshape(n, width)[:, :self.channels].T)

    def lookup(self, uv: np.ndarray, scratch: _Scratch | None = None) -> dict[str, np.ndarray]:
        """Each member's texels (channels, n) float32 at Blender UVs (n, 2)."""
        texels = self(uv[:, 0], uv[:, 1], scratch=scratch)
        return {role: texels[start:start + count] for role, start, count in self.members}


def _lookup(tex: _Sampler | None, uv: np.ndarray, default: Sequence[float]) -> np.ndarray:
    """RGBA (4, n) float64 at Blender UVs (n, 2); None is the constant ``default``."""
    if tex is None:
        return np.broadcast_to(np.asarray(default, dtype=np.float64)[:, None], (4, uv.shape[0]))
    return tex(uv[:, 0], uv[:, 1])


def _uv_lookups(c: ShaderConstants, roles: Sequence[str]) -> tuple[str, ...]:
    """The textures among ``roles`` the shader reads at the G-buffer UV for these constants."""
    has = c.roles
    need_e = not c.fast and ("exponent" in has) and (
        c.exp_source in ("texture", "factor") or c.tint is None or c.rim_ctl != 0.0)
    wanted = {
        "base": True,
        "bump": not c.fast and not c.bamask,  # bamask: flat normal, base alpha mask
        "exponent": need_e,
        "selfillummask": c.selfillum is not None and not c.selfillum["fresnel"],
    }
    return tuple(r for r in roles if r in has and wanted.get(r, False))


def _shared_samplers(samplers: Mapping[str, _Sampler]) -> list[_Sampler]:
    """Samplers read at the same UVs, those on one lattice merged (one lookup serves them all)."""
    groups: dict[object, dict[str, _Sampler]] = {}
    for role, s in samplers.items():
        key = s.lattice()
        groups.setdefault(key if key is not None else ("constant", role), {})[role] = s
    out = []
    for members in groups.values():
        if len(members) == 1:
            (role, s), = members.items()
            s = copy.copy(s)
            s.members = ((role, 0, s.channels),)
            out.append(s)
        else:
            out.append(_Sampler.shared(members))
    return out


def _decode(tex: _Sampler | None, rgba: np.ndarray) -> np.ndarray:
    """spec §2.14: sRGB textures are decoded to linear by the sampler (alpha stays linear)."""
    if tex is not None and tex.colour_space == "sRGB":
        out = np.empty(rgba.shape)
        out[...] = rgba  # float32 texels to float64: exact
        _srgb_to_linear_in_place(out[:3])
        return out
    return np.asarray(rgba)


# Per face +X,-X,+Y,-Y,+Z,-Z: the sign of sc (-z, z, x, x, x, -x) and of tc (-y, -y, z, -z, -y, -y).
_SC_SIGN = np.array([-1.0, 1.0, 1.0, 1.0, 1.0, -1.0])
_TC_SIGN = np.array([-1.0, -1.0, 1.0, -1.0, -1.0, -1.0])


def cube_face_coordinates(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face index (+X,-X,+Y,-Y,+Z,-Z = 0..5) and D3D face coordinates (u right, v down, 0..1)
    of world directions, by the D3D/OpenGL cube map rule (major axis; sc/tc per face)."""
    x, y, z = (np.asarray(a, dtype=np.float64) for a in (x, y, z))
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    # Major axis; ties go to x over y and z, y over z (comparisons with NaN fail: z).
    xmaj = ax >= ay
    xmaj &= ax >= az
    ymaj = ay >= az
    ymaj &= ~xmaj
    zmaj = ~(xmaj | ymaj)
    major = np.where(xmaj, x, np.where(ymaj, y, z))
    face = ymaj.view(np.int8) * np.int8(2)
    face += zmaj.view(np.int8) * np.int8(4)
    face += ~(major >= 0.0)  # the - face (NaN included)
    face = face.astype(np.intp)  # an index: row offsets of large faces overflow small integers
    ma = np.abs(major, out=major)
    np.maximum(ma, 1e-300, out=ma)
    sc = np.where(xmaj, z, x)  # +-z on the x faces, +-x on the others
    sc *= np.take(_SC_SIGN, face)
    tc = np.where(ymaj, z, y)  # +-z on the y faces, -y on the others
    tc *= np.take(_TC_SIGN, face)
    for t in (sc, tc):
        t /= ma
        t += 1.0
        t *= 0.5
    return face, sc, tc


def _cube_samplers(cube: Sequence[np.ndarray] | _PreparedCube) -> _PreparedCube:
    if isinstance(cube, _PreparedCube):
        return cube
    faces = list(cube)
    if len(faces) != 6:
        raise ValueError(f"envmap cube: expected 6 faces (+X,-X,+Y,-Y,+Z,-Z), got {len(faces)}")
    samplers = []
    for i, img in enumerate(faces):
        img = np.asarray(img, dtype=np.float32)
        if img.ndim != 3 or img.shape[-1] not in (3, 4):
            raise ValueError(f"envmap face {i}: expected (H, W, 3|4), got {img.shape}")
        if img.shape[-1] == 3:
            img = np.concatenate([img, np.ones(img.shape[:2] + (1,), np.float32)], axis=-1)
        face = Texture(f"envmap face {i}", "envmap", "raw", img[None], clamp_s=True, clamp_t=True)
        samplers.append(_Sampler(_finite_texture(face), channels=3))
    return _PreparedCube(samplers)


class _PreparedCube:
    def __init__(self, samplers: list[_Sampler]) -> None:
        self.samplers = samplers
        # Faces of one size share one table (face i at rows i * face_rows): one lookup for all.
        first = samplers[0]
        self.stacked: _Sampler | None = None
        self.face_rows = first.h * first.row_w
        if first.constant is None and all(s.h == first.h and s.w == first.w for s in samplers):
            self.stacked = copy.copy(first)
            self.stacked.texels = np.concatenate([s.texels for s in samplers])
            self.stacked.steps = np.concatenate([s.steps for s in samplers])

    def __call__(self, i: int) -> _Sampler:
        return self.samplers[i]


def sample_cube(cube: EnvCube, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Linear RGB (3, n) of an envmap cube along directions (x, y, z).

    ``cube``: six face images (H, W, 3 or 4), linear, in +X,-X,+Y,-Y,+Z,-Z order, each with row 0
    at the top, oriented by the D3D cube map convention (:func:`cube_face_coordinates`), which is
    how the engine's texCUBE reads a VTF cube with the world-space (Z-up) R; bilinear inside a
    face, clamped at its edges (no seamless filtering). Or a callable (n, 3) -> (n, 3).
    """
    return np.asarray(_sample_cube(cube, x, y, z), dtype=np.float64)


def _sample_cube(cube: EnvCube, x: np.ndarray, y: np.ndarray, z: np.ndarray,
                 scratch: _Scratch | None = None) -> np.ndarray:
    """:func:`sample_cube`, with the texels of prepared faces as filtered (float32)."""
    if callable(cube) and not isinstance(cube, _PreparedCube):
        rgb = np.asarray(cube(np.stack([x, y, z], axis=-1)), dtype=np.float64)
        return np.nan_to_num(rgb[..., :3], nan=0.0, posinf=FLT_MAX, neginf=-FLT_MAX).T
    face_sampler = _cube_samplers(cube)
    face, u, v = cube_face_coordinates(x, y, z)
    if face_sampler.stacked is not None:
        v = np.subtract(1.0, v, out=v)
        return face_sampler.stacked(u, v, offset=face * face_sampler.face_rows, scratch=scratch)
    out = np.zeros((3, x.shape[0]))
    for i in range(6):
        sel = np.nonzero(face == i)[0]
        if sel.size == 0:
            continue
        out[:, sel] = face_sampler(i)(u[sel], 1.0 - v[sel])
    return out


def _envmap_from_textures(textures: Mapping[str, Texture]) -> list[np.ndarray] | None:
    tex = textures.get("envmap")
    if tex is None or tex.stand_in:
        return None
    cube_faces = getattr(tex, "cube_faces", None)  # VTF cubemaps: (frames, 6, H, W, 4), Source face order
    if cube_faces is not None:
        faces = np.asarray(cube_faces[0], dtype=np.float64)
    elif tex.frames >= 6:
        faces = tex.pixels[:6].astype(np.float64)
    else:
        return None
    if tex.colour_space == "sRGB":
        faces = np.concatenate([srgb_to_linear(faces[..., :3]), faces[..., 3:]], axis=-1)
    return list(faces)


# --- the shader -----------------------------------------------------------------------------------


def _normalize(x: np.ndarray, y: np.ndarray, z: np.ndarray,
               in_place: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Unit vector and a mask of the vectors too short to have a direction (returned as 0);
    ``in_place`` scales x, y, z themselves (temporaries of the caller)."""
    length = x * x
    length += y * y
    length += z * z
    np.sqrt(length, out=length)
    bad = ~(length > ZERO_LENGTH)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.divide(1.0, length, out=length)
    if bad.any():
        inv[bad] = 0.0
    if in_place:
        x *= inv
        y *= inv
        z *= inv
        return x, y, z, bad
    return x * inv, y * inv, z * inv, bad


def _clip01(x: np.ndarray) -> np.ndarray:
    """saturate(x) in place: np.clip's values, with the SIMD maximum/minimum loops."""
    np.maximum(x, 0.0, out=x)
    return np.minimum(x, 1.0, out=x)


def _shade_block(c: ShaderConstants, tex: Mapping[str, _Sampler], uv_samplers: Sequence[_Sampler],
                 g: dict[str, np.ndarray], eye: np.ndarray, lights: Sequence[Light], cube: np.ndarray,
                 env_cube: EnvCube | None, want_terms: bool, scratch: _Scratch) -> dict[str, np.ndarray]:
    n = g["px"].shape[0]
    uv = g["uv"]
    has = c.roles
    texels: dict[str, np.ndarray] = {}
    for sampler in uv_samplers:  # every texture read at the G-buffer UV, those on one lattice at once
        texels.update(sampler.lookup(uv, scratch))

    def fetch(role: str, default: Sequence[float]) -> np.ndarray:
        found = texels.get(role)
        return found if found is not None else _lookup(None, uv, default)

    # §7 step 1: base = srgb_to_linear(base.rgb); white without a base texture
    base_tex = tex.get("base")
    base4 = _decode(base_tex, fetch("base", WHITE))
    base, base_a = base4[:3], base4[3]

    # §7 step 2: tangent-space normal and Phong mask
    if c.fast:
        nts = None  # (0, 0, 1)
        mask = base_a
    else:
        bump = fetch("bump", FLAT_BUMP)
        if c.bamask:
            nts = None  # lerp(2*bump - 1, (0,0,1), 1): flat
            mask = base_a
        else:  # not renormalised in tangent space (spec §2.2); not needed when N is given
            nts = 2.0 * bump[:3] - 1.0 if g.get("nx") is None else None
            mask = bump[3]
    if c.luminance_mask:  # spec §6 (later branches only): lerp(mask, luminance(base), ctrl)
        lum = 0.3 * base[0] + 0.59 * base[1] + 0.11 * base[2]
        mask = mask + (lum - mask) * c.luminance_mask

    # §7 step 3: N = normalize(S*n.x + T*n.y + Nv*n.z)
    has_vn = g.get("vnx") is not None
    unit_vn: list[tuple[np.ndarray, ...]] = []

    def vertex_normal() -> tuple[np.ndarray, ...]:  # normalised when first needed (fallbacks, self-illum)
        if not unit_vn:
            unit_vn.append(_normalize(g["vnx"], g["vny"], g["vnz"]))
        return unit_vn[0]

    if g.get("nx") is not None:
        nx, ny, nz, nbad = _normalize(g["nx"], g["ny"], g["nz"])
    elif nts is None:
        nx, ny, nz, nbad = vertex_normal()
    else:
        if g.get("sx") is None:
            raise ValueError("G-buffer: applying the normal map needs tangent and binormal_sign (spec §2.2)")
        sx, sy, sz = g["sx"], g["sy"], g["sz"]
        ix, iy, iz = g["vnx"], g["vny"], g["vnz"]
        if nts.dtype != np.float64:
            nts = nts.astype(np.float64)  # exact; each component is used three times below
        if g.get("bx") is not None:
            tx, ty, tz = g["bx"], g["by"], g["bz"]
        else:  # spec §2.1: binormal = cross(N, S) * tangent.w
            w = g["bs"]
            tx, ty, tz = iy * sz, iz * sx, ix * sy
            tx -= iz * sy
            ty -= ix * sz
            tz -= iy * sx
            if not (w == 1.0).all():  # times 1 changes nothing
                tx *= w
                ty *= w
                tz *= w
        comps = []
        for s_, t_, i_ in ((sx, tx, ix), (sy, ty, iy), (sz, tz, iz)):
            a = s_ * nts[0]
            a += t_ * nts[1]
            a += i_ * nts[2]
            comps.append(a)
        nx, ny, nz, nbad = _normalize(*comps, in_place=True)
    if nbad.any() and has_vn:  # documented fallback 1: the vertex normal
        vnx, vny, vnz, vbad = vertex_normal()
        nx, ny, nz = np.where(nbad, vnx, nx), np.where(nbad, vny, ny), np.where(nbad, vnz, nz)
        nbad = nbad & vbad

    # §7 step 4: V = normalize(eye - P), N·V
    vx, vy, vz, vbad_eye = _normalize(eye[0] - g["px"], eye[1] - g["py"], eye[2] - g["pz"], in_place=True)
    if nbad.any():  # documented fallback 2: face the camera
        nx, ny, nz = np.where(nbad, vx, nx), np.where(nbad, vy, ny), np.where(nbad, vz, nz)
        still = nbad & vbad_eye
        if still.any():
            nx, ny, nz = np.where(still, 0.0, nx), np.where(still, 0.0, ny), np.where(still, 1.0, nz)
    if vbad_eye.any():  # eye on the surface: V = N
        vx, vy, vz = np.where(vbad_eye, nx, vx), np.where(vbad_eye, ny, vy), np.where(vbad_eye, nz, vz)
    ndv = nx * vx
    ndv += ny * vy
    ndv += nz * vz

    # §7 step 5: Fresnel ranges F (unclamped), F4, reflected eye vector R
    f = _clip01(1.0 - ndv)
    f2 = f * f
    gg = f2 - 0.5
    x0, y0, z0 = c.ranges
    slopes = np.array([2.0 * (y0 - x0), 2.0 * (z0 - y0)])  # below / above f^2 = 0.5
    F = np.take(slopes, (gg >= 0.0).view(np.int8))
    F *= gg
    F += y0
    two_ndv = ndv
    two_ndv *= 2.0
    rx, ry, rz = nx * two_ndv, ny * two_ndv, nz * two_ndv
    rx -= vx
    ry -= vy
    rz -= vz

    # §7 step 5b: exponent texture, exponent k, specular tint Tn
    need_e = not c.fast and ("exponent" in has) and (
        c.exp_source in ("texture", "factor") or c.tint is None or c.rim_ctl != 0.0)
    e_tex = tex.get("exponent") if need_e else None
    e = fetch("exponent", WHITE)
    e_uniform = e_tex is None or e_tex.constant is not None  # stand-in: k is one number
    k: float | np.ndarray
    kc = constant_exponent(c)
    if kc is not None:
        k = kc
    elif c.exp_source == "factor" and c.exp_factor != 0.0:
        k = 1.0 + c.exp_factor * (float(e[0, 0]) if e_uniform else e[0])  # spec §2.5 MP: 1 + factor * e.r
    else:
        k = exponent_from_texel(float(e[0, 0]) if e_uniform else e[0])  # spec §2.5: 1 + 149 * e.r
    if np.ndim(k) == 0:
        k = float(k)  # scalar pow is several times faster than a per-pixel one
    if c.fast:
        tn = None  # spec §1.2: tint 1
    elif c.tint is not None:
        tn = c.tint[:, None]
    else:
        tn = base - 1.0  # spec §2.6: lerp(1, base, e.g), base before $color
        tn *= e[1]
        tn += 1.0

    # §7 step 6: ambient cube + up to 4 local lights
    D = sample_components(cube, nx, ny, nz)
    S = Rm = None
    lightwarp = tex.get("lightwarp") if "lightwarp" in has else None
    phongwarp = tex.get("phongwarp") if ("phongwarp" in has and c.skin) else None
    # The warps' v does not depend on the light: their row lookups are made once per block.
    lightwarp_rows = lightwarp.rows(np.full(n, LIGHTWARP_V)) if lightwarp is not None else None
    warp_rows = phongwarp.rows(1.0 - F) if phongwarp is not None else None  # D3D v = F, Blender v = 1 - F
    k_plain = bool(np.all(k >= 0.0))  # pow needs none of the documented special cases
    for light in lights:
        lx, ly, lz, att = light_vectors(light, g["px"], g["py"], g["pz"])
        col = np.asarray(light.color)[:, None]
        ndl = nx * lx
        ndl += ny * ly
        ndl += nz * lz
        if c.half_lambert:  # spec §2.4: h = saturate(0.5 N·L + 0.5), always on in SDK 2013
            h = 0.5 * ndl
            h += 0.5
            _clip01(h)
        else:  # spec §6 $phongdisablehalflambert (later branches): saturate(N·L)
            h = _clip01(ndl.copy())
        if lightwarp is not None:  # spec §2.4: 2 * lightwarp(h).rgb, h unsquared, local lights only
            warp = lightwarp(h, rows=lightwarp_rows, scratch=scratch)
            lit = col * (att * 2.0)
            lit *= warp
        else:
            if c.half_lambert:
                h *= h
            h *= att
            lit = col * h
        D += lit
        if not c.skin:
            continue
        lr = rx * lx
        lr += ry * ly
        lr += rz * lz
        _clip01(lr)
        nl_att = _clip01(ndl)
        nl_att *= att
        s = np.power(lr, k) if k_plain and np.ndim(k) else phong_pow(lr, k)
        spec = s * nl_att
        spec = col * spec
        if phongwarp is not None:  # spec §2.7: s * phongwarp(u = s, v = F).rgb
            spec *= phongwarp(s, rows=warp_rows, scratch=scratch)
        if S is None:
            S = spec
        else:
            S += spec
        if c.rim_on:  # spec §2.7: rim lobe with kr, no warp
            rim = phong_pow(lr, c.rim_exponent)
            rim *= nl_att
            rim = col * rim
            if Rm is None:
                Rm = rim
            else:
                Rm += rim
    if c.skin and S is None:
        S = np.zeros((3, n))
        Rm = np.zeros((3, n)) if c.rim_on else None

    # §7 step 7: envmap (uses the mask before Fresnel, spec §2.11)
    env = None
    if c.env is not None and env_cube is not None:
        if c.selfillum is not None and c.selfillum["fresnel"]:
            em = base_a + (c.invert - base_a) * c.env["nmae"]
        else:
            em = base_a + (mask - base_a) * c.env["nmae"]
        em = em + (1.0 - 2.0 * em) * c.invert
        fres = F - 1.0
        fres *= c.env["fresnel"]
        fres += 1.0
        weight = c.env["scale"] * fres
        weight *= em
        env = _sample_cube(env_cube, rx, ry, rz, scratch)
        env = env * weight  # float32 texels times float64: the float64 product
        env *= c.env["tint"][:, None]

    # §7 step 8: Fresnel through the mask, boost
    if S is not None:
        if phongwarp is None:
            mask = mask * F
        S *= mask * c.boost

    # §7 step 9: albedo, diffuse, self-illumination
    M = c.color[:, None]
    if c.blendtint:  # spec §2.8
        albedo = base + ((base * M + (M - base * M) * c.blend_over) - base) * base_a
    else:
        albedo = base * M
    Dc = D
    Dc *= albedo
    diffuse_term = Dc
    if c.selfillum is not None:
        si = c.selfillum
        if si["fresnel"]:  # spec §2.9 $selfillumfresnel
            mn, mx, ex = si["minmaxexp"]
            bias = mn / mx if mx != 0.0 else 0.0
            scale = 1.0 - bias
            if has_vn:
                ux, uy, uz, _ = vertex_normal()
            else:
                ux, uy, uz = nx, ny, nz
            s_fr = phong_pow(np.clip(ux * vx + uy * vy + uz * vz, 0.0, 1.0), ex) * scale + bias
            target = si["tint"][:, None] * albedo * mx
            Dc = Dc + (target - Dc) * (base_a * np.clip(s_fr, 0.0, 1.0))
        else:
            silmask = tex.get("selfillummask") if "selfillummask" in has else None
            m = fetch("selfillummask", WHITE) if silmask is not None else base_a
            Dc = Dc + (si["tint"][:, None] * albedo - Dc) * m
        Dc = np.maximum(Dc, 0.0)

    # §7 step 10: rim folded in with max(), plus the ambient cube along V gated by N.z
    spec_only = S
    if Rm is not None and S is not None:
        rim_mask = 1.0 + (e[3] - 1.0) * c.rim_ctl
        f2 *= f2
        rmul = rim_mask * f2
        amb_v = sample_components(cube, vx, vy, vz)
        gate = rmul * nz
        _clip01(gate)
        gate *= c.rim_boost
        amb_v *= gate
        Rm *= rmul
        S = np.maximum(S, Rm)
        S += amb_v

    # §7 step 11: final colour and alpha
    rgb = Dc.copy() if want_terms else Dc
    spec_term = rim_term = None
    if S is not None:
        st = S if tn is None else S * tn
        rgb += st
        if want_terms:
            spec_term = spec_only if tn is None else spec_only * tn
            rim_term = st - spec_term
    if env is not None:
        rgb += env
    if c.selfillum is not None or c.blendtint:
        alpha = np.full(n, c.alpha)
    else:
        alpha = base_a * c.alpha + (c.alpha - base_a * c.alpha) * c.bamask
    out = {"rgb": rgb, "alpha": np.broadcast_to(alpha, (n,)), "normal": (nx, ny, nz)}
    if want_terms:
        zero = np.zeros((3, n))
        out["diffuse"] = diffuse_term
        out["selfillum"] = Dc - diffuse_term
        out["specular"] = zero if spec_term is None else spec_term
        out["rim"] = zero if rim_term is None else rim_term
        out["envmap"] = zero if env is None else env
    return out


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
    if len(lights) > MAX_LIGHTS:
        raise ValueError(f"{len(lights)} lights: the skin shader takes at most {MAX_LIGHTS} (spec §3 NUM_LIGHTS);"
                         " fold the rest into the ambient cube")
    eye = np.asarray(camera_position, dtype=np.float64)
    if eye.shape != (3,) or not np.isfinite(eye).all():
        raise ValueError(f"camera position: expected 3 finite numbers, got {camera_position!r}")
    cube = as_cube_array(ambient_cube)
    tex = {role: _finite_texture(t) for role, t in textures.items() if t is not None}
    c = shader_constants(material, tex)
    # Tables on first use: textures read through a shared sampler need none of their own.
    samplers = {role: _Sampler(t, channels=4 if role in ("base", "bump", "exponent") else 3, tables=False)
                for role, t in tex.items() if role in c.roles and role != "envmap"}
    uv_samplers = _shared_samplers({role: samplers[role] for role in _uv_lookups(c, list(samplers))})
    warnings = list(c.warnings)
    env_cube = envmap
    if c.env is not None and env_cube is None:
        env_cube = _envmap_from_textures(tex)
        if env_cube is None:
            warnings.append(f"{material.path}: no envmap cube given; the envmap term is 0")

    if env_cube is not None and not callable(env_cube):
        env_cube = _cube_samplers(env_cube)  # once, not per block

    shape = gbuffer.shape
    count = int(np.prod(shape, dtype=np.int64))
    inputs = {
        "p": gbuffer.position, "uv": gbuffer.uv, "n": gbuffer.normal, "vn": gbuffer.vertex_normal,
        "s": gbuffer.tangent, "b": gbuffer.binormal, "bs": gbuffer.binormal_sign,
    }
    flat = {k: v.reshape(count, -1) for k, v in inputs.items() if v is not None}
    covered = np.ones(count, dtype=bool) if gbuffer.coverage is None else gbuffer.coverage.reshape(count) > 0.5
    for arr in flat.values():
        if not np.isfinite(np.sum(arr)):  # non-finite if any value is (or if the sum overflows); then per pixel
            good = np.isfinite(arr).all(axis=1)
            if (covered & ~good).any():
                warnings.append(f"{int((covered & ~good).sum())} G-buffer pixels have non-finite inputs; left out")
            covered &= good
    every = bool(covered.all())
    index = None if every else np.nonzero(covered)[0]
    m = count if every else index.size
    if "s" in flat and "b" not in flat and "bs" not in flat:
        flat["bs"] = np.ones((count, 1))  # binormal sign +1 when none is given

    blank = np.empty if every else np.zeros  # every pixel is written, or the rest stays 0
    rgb = blank((count, 3))
    alpha = blank(count)
    normal = blank((count, 3))
    term_arrays = {name: blank((count, 3)) for name in TERMS} if terms else None
    scratch = _Scratch()
    for start in range(0, m, CHUNK):
        # Cache-sized blocks; components are strided views of the (n, 3) inputs (no big copies).
        sel = slice(start, min(start + CHUNK, m)) if every else index[start:start + CHUNK]

        def rows(key: str, sel: slice | np.ndarray = sel) -> np.ndarray:
            return flat[key][sel] if every else np.take(flat[key], sel, axis=0)  # take: whole rows, fast

        g: dict[str, np.ndarray] = {"uv": rows("uv")}
        p = rows("p")
        g["px"], g["py"], g["pz"] = p[:, 0], p[:, 1], p[:, 2]
        for key in ("n", "vn", "s", "b"):
            if key in flat:
                a = rows(key)
                g[key + "x"], g[key + "y"], g[key + "z"] = a[:, 0], a[:, 1], a[:, 2]
        if "bs" in flat:
            g["bs"] = rows("bs")[:, 0]
        block = _shade_block(c, samplers, uv_samplers, g, eye, lights, cube, env_cube, terms, scratch)
        alpha[sel] = block["alpha"]
        outputs = [(rgb, block["rgb"]), (normal, block["normal"])]
        if term_arrays is not None:
            outputs += [(term_arrays[name], block[name]) for name in TERMS]
        for full, part in outputs:
            # Component by component: a (3, n) -> (n, 3) copy in one go runs 3-element inner loops;
            # scattered rows go as 24-byte items (np.put), much faster than fancy assignment.
            if every:
                for i in range(3):
                    full[sel, i] = part[i]
            else:
                staged = scratch.get(("rows out",), (len(sel), 3), np.float64)
                for i in range(3):
                    staged[:, i] = part[i]
                np.put(full.view("V24").reshape(count), sel, staged.view("V24").reshape(len(sel)))
    return ModelResult(
        rgb=rgb.reshape(shape + (3,)),
        alpha=alpha.reshape(shape),
        terms=None if term_arrays is None else {k: v.reshape(shape + (3,)) for k, v in term_arrays.items()},
        normal=normal.reshape(shape + (3,)),
        coverage=covered.reshape(shape),
        warnings=tuple(warnings),
    )
