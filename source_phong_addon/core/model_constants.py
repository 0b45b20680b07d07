"""spec §7 "constants resolved on the CPU": what the skin shader runs with for a material, each
value made finite (core/model.py's numerics), and which textures the shader reads for them."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .detail import DETAIL_MODES, DetailConstants
from .params import SourceMaterial, reads_exponent_texture, uniform_exponent
from .sampler import FLT_MAX
from .texture import Texture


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


@dataclass(frozen=True)
class EnvConstants:
    """spec §2.11: the envmap constants of the skin path."""

    tint: np.ndarray  # (3,) $envmaptint
    fresnel: float  # $envmapfresnel
    nmae: float  # $normalmapalphaenvmapmask as 0 / 1 (a lerp factor)
    scale: float  # ENV_MAP_SCALE of the profile (spec §2.12)


@dataclass(frozen=True)
class SelfIllumConstants:
    """spec §2.9."""

    tint: np.ndarray  # (3,) $selfillumtint
    fresnel: bool  # $selfillumfresnel
    min_max_exp: np.ndarray  # (3,) $selfillumfresnelminmaxexp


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
    env: EnvConstants | None
    selfillum: SelfIllumConstants | None
    detail: DetailConstants | None
    blendtint: bool
    blend_over: float
    color: np.ndarray
    alpha: float
    alpha_blend: bool  # the framebuffer blends with the shader's alpha; else it writes alpha 1
    additive: bool  # $additive: the colour is added to what is behind
    alpha_test_reference: float | None  # $alphatest: pixels with alpha < this are discarded
    roles: frozenset[str]
    warnings: tuple[str, ...] = field(default=())


def _bound_roles(material: SourceMaterial, textures: Mapping[str, Texture], w: list[str]) -> set[str]:
    """The texture roles the shader binds: a combo needs both the material's slot and a texture."""
    roles = set()
    for role in material.textures:
        if role in textures:
            roles.add(role)
        elif role in ("lightwarp", "phongwarp", "selfillummask", "detail"):
            w.append(f"{material.path}: no texture given for ${role}; that combo is left out")
        elif role != "envmap":
            w.append(f"{material.path}: no texture given for '{role}'; using the engine's stand-in")
    detail = getattr(material, "detail", None)
    if "detail" in roles and (detail is None or int(detail.blend_mode) not in DETAIL_MODES):
        mode = None if detail is None else int(detail.blend_mode)
        w.append(f"{material.path}: $detailblendmode {mode} is not one of the skin shader's DETAIL_BLEND_MODE"
                 " 0..6; the detail texture is ignored")
        roles.discard("detail")
    return roles


def _exponent_constants(material: SourceMaterial, w: list[str]) -> tuple[str, float, float]:
    """spec §2.5: (source, value, factor) of the exponent."""
    ex = material.exponent
    exp_source = ex.source
    if exp_source in ("texture", "factor"):
        exp_value = 150.0  # unused: k comes from the texture (white stand-in -> 150) or the factor
    elif math.isnan(ex.value):
        # C++ (spec §1.1): only a value > 0 counts, and NaN > 0 is false -> c11.w = -1 (texture, or 0
        # in FASTPATH); the model follows the same comparison.
        w.append("$phongexponent is NaN; treated as undefined (exponent texture)")
        exp_source, exp_value = ("fastpath", 0.0) if material.fastpath else ("texture", 150.0)
    else:
        exp_value = _finite(ex.value, 150.0, "$phongexponent", w)
    return exp_source, exp_value, _finite(ex.factor, 0.0, "$phongexponentfactor", w)


def _tint_constant(material: SourceMaterial, w: list[str]) -> np.ndarray | None:
    if material.tint is None:
        return None
    tint = _finite3(material.tint, (1.0, 1.0, 1.0), "$phongtint", w)
    return None if tint[0] < 0.0 else tint  # spec §2.6: c26.r >= 0 is tested; negative r: albedo tint


def _env_constants(material: SourceMaterial, w: list[str]) -> EnvConstants | None:
    e = material.envmap
    if e is None:
        return None
    return EnvConstants(tint=_finite3(e.tint, (1.0, 1.0, 1.0), "$envmaptint", w),
                        fresnel=_finite(e.fresnel, 0.0, "$envmapfresnel", w),
                        nmae=1.0 if e.normalmap_alpha_mask else 0.0, scale=_finite(e.scale, 1.0, "ENV_MAP_SCALE", w))


def _selfillum_constants(material: SourceMaterial, w: list[str]) -> SelfIllumConstants | None:
    s = material.selfillum
    if s is None:
        return None
    return SelfIllumConstants(
        tint=_finite3(s.tint, (1.0, 1.0, 1.0), "$selfillumtint", w), fresnel=bool(s.fresnel),
        min_max_exp=_finite3(s.fresnel_min_max_exp, (0.0, 1.0, 1.0), "$selfillumfresnelminmaxexp", w))


DEFAULT_ALPHA_REF = 0.7  # CShaderShadowDX8::SetDefaultState: AlphaFunc(SHADER_ALPHAFUNC_GEQUAL, 0.7f)


def alpha_test_reference(material: SourceMaterial, w: list[str]) -> float:
    """The alpha test's reference: $alphatestreference when > 0 (DrawSkin_DX9_Internal and the
    generic helper call AlphaFunc(GEQUAL, ref) only then), else the default shadow state's 0.7."""
    ref = _finite(getattr(material, "alpha_test_reference", 0.0), 0.0, "$alphatestreference", w)
    return ref if ref > 0.0 else DEFAULT_ALPHA_REF


VTF_ALPHA_FLAGS = 0x1000 | 0x2000  # ONEBITALPHA | EIGHTBITALPHA (SDK 2013 public/vtf/vtf.h)


def texture_is_translucent(tex: Texture) -> bool:
    """ITexture::IsTranslucent: the VTF has the ONEBITALPHA or EIGHTBITALPHA flag (the meaning of
    "translucent" in spec §2.9). An image that is no VTF (a loose PNG/TGA, or one built in code)
    has no such flags: it counts as translucent when a texel's alpha is below 1. A stand-in never."""
    if tex.stand_in:
        return False
    if tex.source_file.lower().endswith(".vtf"):
        return bool(tex.flags & VTF_ALPHA_FLAGS)
    return bool((tex.pixels[..., 3] < 1.0).any())


def alpha_blends(material: SourceMaterial, base: Texture | None, alpha: float) -> bool:
    """Whether the framebuffer blends with the shader's output alpha, as the engine's
    SetNormalBlendingShadowState / SetAdditiveBlendingShadowState decide (BaseShader.cpp; not in
    the spec): $alpha < 1 (IsAlphaModulating), or $vertexalpha (requested in the vertex format,
    spec §1.1, though the skin shader never reads the vertex alpha), or a translucent base texture
    that is opacity: $translucent or $alphatest set, no $selfillum (TextureIsTranslucent), and not
    $alphatest (an alpha-tested texture is drawn opaque where it passes). Otherwise the pixel is
    written opaque: alpha 1, whatever §7 step 11's alpha is. DrawSkin_DX9_Internal sets this
    blend state only when $basetexture is a texture (the error texture when its file is missing):
    without one the skin path is drawn opaque whatever $alpha says."""
    if not material.has("base"):
        return False
    if alpha < 1.0 or getattr(material, "vertex_alpha", False):
        return True
    if base is None or material.selfillum is not None or material.alpha_test or not material.translucent:
        return False
    return texture_is_translucent(base)


def _detail_constants(material: SourceMaterial, roles: set[str], w: list[str]) -> DetailConstants | None:
    """The skin shader's detail: no $detailtint (SDK 2013 skin_dx9_helper.cpp sets it only under
    ``#if 0``), the texture sRGB-read unless mode 0 (spec §2.14)."""
    d = getattr(material, "detail", None)
    if d is None or "detail" not in roles:
        return None
    return DetailConstants(scale=_finite(d.scale, 4.0, "$detailscale", w), blend_mode=int(d.blend_mode),
                           blend_factor=_finite(d.blend_factor, 1.0, "$detailblendfactor", w))


def shader_constants(material: SourceMaterial, textures: Mapping[str, Texture]) -> ShaderConstants:
    """The constants the shader runs with; a combo needs both the material's slot and a texture."""
    w: list[str] = []
    roles = _bound_roles(material, textures, w)
    fast = bool(material.fastpath)
    boost = _finite(material.boost, 1.0, "$phongboost", w)
    r = _finite3(material.fresnel_ranges, (0.0, 0.5, 1.0), "$phongfresnelranges", w)
    exp_source, exp_value, exp_factor = _exponent_constants(material, w)
    tint = _tint_constant(material, w)
    rim = material.rim
    env = _env_constants(material, w)
    selfillum = _selfillum_constants(material, w)
    alpha = min(max(_finite(material.alpha, 1.0, "$alpha", w), 0.0), 1.0)
    if not material.phong:
        w.append(f"{material.path}: $phong does not run the skin path (spec §0); specular and rim are off")
    return ShaderConstants(
        skin=bool(material.phong),
        fast=fast,
        bamask=1.0 if material.basemap_alpha_phong_mask else 0.0,
        invert=1.0 if material.invert_phong_mask else 0.0,
        boost=boost,
        ranges=(float(r[0]), float(r[1]), float(r[2])),
        exp_source=exp_source,
        exp_value=exp_value,
        exp_factor=exp_factor,
        tint=tint,
        half_lambert=bool(material.half_lambert),
        luminance_mask=_finite(material.luminance_phong_mask, 0.0, "$basemapluminancephongmask", w),
        rim_on=bool(rim.enabled) and material.phong,
        rim_exponent=max(_finite(rim.exponent, 4.0, "$rimlightexponent", w), 1.0),  # spec §1.1 max(v, 1)
        rim_boost=_finite(rim.boost, 1.0, "$rimlightboost", w),
        rim_ctl=0.0 if fast else _finite(rim.mask, 0.0, "$rimmask", w),  # spec §1.2: fastpath rim mask 0
        env=env,
        selfillum=selfillum,
        detail=_detail_constants(material, roles, w),
        # skin_dx9_helper.cpp: "can't do both BLENDTINTBYBASEALPHA and SELFILLUM, so let selfillum win"
        blendtint=bool(material.blend_tint_by_base_alpha) and selfillum is None,
        blend_over=_finite(material.blend_tint_color_over_base, 0.0, "$blendtintcoloroverbase", w),
        color=_finite3(material.color, (1.0, 1.0, 1.0), "$color", w),
        alpha=alpha,
        alpha_blend=alpha_blends(material, textures.get("base") if "base" in roles else None, alpha),
        additive=bool(getattr(material, "additive", False)),
        alpha_test_reference=alpha_test_reference(material, w) if material.alpha_test else None,
        roles=frozenset(roles),
        warnings=tuple(w),
    )


def constant_exponent(c: ShaderConstants) -> float | None:
    """k when it does not depend on the exponent texel (params.uniform_exponent), else None.

    Unlike SourceMaterial.constant_exponent, a missing exponent texture still gives None: the
    model samples the engine's white stand-in like a texture (R = 1 exactly, so the same k)."""
    return uniform_exponent(c.exp_source, c.exp_value, c.exp_factor, c.fast, True)


def needs_exponent_texture(c: ShaderConstants) -> bool:
    """The shader reads the bound exponent texture (params.reads_exponent_texture); ``c.tint``
    is None for the albedo tint, negative $phongtint red included (spec §2.6)."""
    return reads_exponent_texture(constant_exponent(c), c.fast, "exponent" in c.roles, c.tint is None,
                                  c.rim_ctl != 0.0)


def uv_lookups(c: ShaderConstants) -> tuple[str, ...]:
    """The bound textures the shader reads at the G-buffer UV for these constants."""
    wanted = {
        "base": True,
        "bump": not c.fast and not c.bamask,  # bamask: flat normal, base alpha mask
        "exponent": needs_exponent_texture(c),
        "selfillummask": c.selfillum is not None and not c.selfillum.fresnel,
    }
    return tuple(r for r in wanted if r in c.roles and wanted[r])

