"""Resolution: the evaluated VMT variables to the constants the shader uses (spec §1, §7).

``read_material(path)`` is the public entry point: read + evaluate (``vmt.py``) + resolve into
the frozen ``SourceMaterial``. Defaults are the *runtime* ones of the C++ code (spec §1.0), taken
from the parameter table (``param_table.py``), never the SHADER_PARAM help defaults; switches
are ``int(value) != 0`` (spec §1.0: ``0.9`` is off).

``resolve`` runs the engine's own stages in order, one function each: shader choice and
fallback, the skin-path gate, FASTPATH_NOBUMP, exponent, tint, rim, diffuse, self-illumination,
envmap, albedo, opacity, detail, unknown keys. ``apply_texture_rules`` runs the init-time rules
that need the decoded textures (the opaque-base rule of spec §2.9).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Protocol

from . import vtf
from .param_table import PARAMETERS, float_default, runtime_defaults, vec3_default
from .params import (
    ROLE_COLOUR_SPACE,
    ColourSpace,
    Detail,
    EnvMap,
    Exponent,
    Param,
    ProxySpec,
    Rim,
    SelfIllum,
    SourceMaterial,
    TextureRole,
    TextureSlot,
    Vec3,
)
from .profiles import Profile, get_profile
from .vmt import EffectiveVar, EvaluatedMaterial, c_atof, normalise_texture_path, read_vmt

if TYPE_CHECKING:
    from .texture import Texture

__all__ = [
    "MODELLED_SHADERS",
    "SHADER_FALLBACKS",
    "TEXTURE_ROLES",
    "apply_texture_rules",
    "gamma_to_linear_table",
    "read_material",
    "resolve",
    "shader_model",
    "texture_is_translucent",
]


class FileSource(Protocol):
    """What resolution reads files through (``GameFileSystem``)."""

    def read(self, path: str) -> bytes | None: ...


# --- shaders (spec §0) ---------------------------------------------------------------------------
SKIN_SHADER = "vertexlitgeneric"  # hands Phong to the skin shader (spec §0 WantsSkinShader)
MODELLED_SHADERS = frozenset({"vertexlitgeneric", "unlitgeneric"})
# Shaders recognised but not modelled, and the modelled shader that stands in for each. A model
# has no lightmap, so the world shaders fall back to UnlitGeneric (base × $color, lightmap 1).
_NOT_MODELLED = (
    "lightmappedgeneric worldvertextransition lightmapped_4wayblend lightmappedreflective wireframe sprite "
    "spritecard splinecard refract eyerefract eyes teeth water cable decalmodulate modulate "
    "unlittwotexture monitorscreen"
).split()
SHADER_FALLBACKS: Mapping[str, str] = MappingProxyType(dict.fromkeys(_NOT_MODELLED, "unlitgeneric"))


def shader_model(shader: str) -> str:
    """Which modelled shader draws ``shader`` here: itself, or its fallback (UnlitGeneric)."""
    return shader if shader in MODELLED_SHADERS else SHADER_FALLBACKS.get(shader, "unlitgeneric")


# role -> VMT parameter (spec §1.1)
TEXTURE_ROLES: dict[TextureRole, str] = {
    "base": "$basetexture",
    "bump": "$bumpmap",
    "exponent": "$phongexponenttexture",
    "lightwarp": "$lightwarptexture",
    "phongwarp": "$phongwarptexture",
    "envmap": "$envmap",
    "selfillummask": "$selfillummask",
    "detail": "$detail",
}

# SDK 2013 VertexLitGeneric parameters ([MP] vertexlitgeneric_dx9.cpp BEGIN_SHADER_PARAMS) and the
# BaseShader standard ones; a key outside these (and the flags) is no shader variable at all.
VLG_PARAMS = frozenset(
    """$flags $flags_defined $flags2 $flags_defined2 $color $alpha $basetexture $frame
    $basetexturetransform $flashlighttexture $flashlighttextureframe $color2 $srgbtint
    $albedo $compress $stretch $selfillumtint $detail $detailframe $detailscale $envmap $envmapframe
    $envmapmask $envmapmaskframe $envmapmasktransform $envmaptint $bumpmap $bumpcompress $bumpstretch
    $bumpframe $bumptransform $envmapcontrast $envmapsaturation $selfillum_envmapmask_alpha
    $selfillumfresnel $selfillumfresnelminmaxexp $alphatestreference $flashlightnolambert $lightmap
    $ambientonly $phongexponent $phongtint $phongalbedotint $lightwarptexture $phongwarptexture
    $phongfresnelranges $phongboost $phongexponenttexture $phong $basemapalphaphongmask
    $invertphongmask $envmapfresnel $selfillummask $detailblendmode $detailblendfactor $detailtint
    $detailtexturetransform $rimlight $rimlightexponent $rimlightboost $rimmask $seamless_base
    $seamless_detail $seamless_scale $emissiveblendenabled $emissiveblendbasetexture
    $emissiveblendscrollvector $emissiveblendstrength $emissiveblendtexture $emissiveblendtint
    $emissiveblendflowtexture $time $cloakpassenabled $cloakfactor $cloakcolortint $refractamount
    $sheenpassenabled $sheenmap $sheenmapmask $sheenmapmaskframe $sheenmaptint $sheenmapmaskscalex
    $sheenmapmaskscaley $sheenmapmaskoffsetx $sheenmapmaskoffsety $sheenmapmaskdirection $sheenindex
    $fleshinteriorenabled $fleshinteriortexture $fleshinteriornoisetexture $fleshbordertexture1d
    $fleshnormaltexture $fleshsubsurfacetexture $fleshcubetexture $fleshbordernoisescale
    $fleshdebugforcefleshon $flesheffectcenterradius1 $flesheffectcenterradius2
    $flesheffectcenterradius3 $flesheffectcenterradius4 $fleshsubsurfacetint $fleshborderwidth
    $fleshbordersoftness $fleshbordertint $fleshglobalopacity $fleshglossbrightness
    $fleshscrollspeed $separatedetailuvs $linearwrite $depthblend $depthblendscale
    $blendtintbybasealpha $blendtintcoloroverbase $phongexponentfactor""".split()
)
# what SourceMaterial carries: the parameter table (a row may still be unsupported by a profile)
HONOURED = frozenset(p.name for p in PARAMETERS if p.name != "$basealphaenvmapmask")
HONOURED_EVERY_SHADER = frozenset(p.name for p in PARAMETERS if p.scope == "all")
INERT = frozenset(
    "$model $surfaceprop $nodecal $decal $keywords $flags $flags_defined $flags2 $flags_defined2 "
    "$softwareskin $use_in_fillrate_mode $debug".split()
)
_VEC3 = frozenset(p.name for p in PARAMETERS if p.type == "vec3")
_SWITCHES = tuple(p.name for p in PARAMETERS if p.is_switch)
_RUNTIME_DEFAULTS = runtime_defaults()  # spec §1.0


def gamma_to_linear_table(c: float) -> float:
    """spec §2.14: the 256-entry GammaToLinear table ($color, $color2)."""
    if c > 1.0:
        return c
    if c >= 0.95:
        return 1.0
    if c < 0.0:
        return 0.0
    return float((round(c * 255.0) / 255.0) ** 2.2)


class _Vars:
    """Typed access to the evaluated variables, with the engine's undefined-var semantics; an
    omitted default is the parameter table's runtime default."""

    def __init__(self, mat: EvaluatedMaterial):
        self.mat = mat

    def get(self, name: str) -> EffectiveVar | None:
        return self.mat.get(name)

    def defined(self, name: str) -> bool:
        return self.get(name) is not None

    def texture(self, name: str) -> str | None:
        v = self.mat.vars.get(name)
        if v is None or v.value.kind != "string" or not v.raw.strip():
            return None
        return normalise_texture_path(v.raw)

    def flag(self, name: str) -> bool:
        v = self.get(name)
        return v is not None and v.value.int_value != 0

    def int(self, name: str, default: int = 0) -> int:
        v = self.get(name)
        return default if v is None else v.value.int_value

    def float(self, name: str, default: float | None = None) -> float:
        v = self.get(name)
        if v is not None:
            return v.value.number
        return float_default(name) if default is None else default

    def vec3(self, name: str, default: Vec3 | None = None) -> Vec3:
        v = self.get(name)
        if v is not None:
            return v.value.vec3()
        return vec3_default(name) if default is None else default


@dataclass
class _Ctx:
    """The state one resolution shares between its stages."""

    mat: EvaluatedMaterial
    prof: Profile
    fs: FileSource | None
    v: _Vars
    textures: dict[str, TextureSlot] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    unsupported: list[str] = field(default_factory=list)

    def warn(self, text: str) -> None:
        self.warnings.append(text)

    def has(self, role: str) -> bool:
        return role in self.textures

    def not_in_profile(self, name: str, text: str) -> None:
        self.warn(text)
        self.unsupported.append(name)


# --- stages --------------------------------------------------------------------------------------


def _choose_shader(c: _Ctx) -> bool:
    """Shader choice and fallback (spec §0); True for VertexLitGeneric."""
    shader = c.mat.shader
    if shader in MODELLED_SHADERS:
        return shader == SKIN_SHADER
    known = "recognised but not modelled" if shader in SHADER_FALLBACKS else "not a shader this add-on knows"
    c.warn(
        f"shader {c.mat.shader_name!r} is {known}: drawn as UnlitGeneric (base texture × $color × $alpha, "
        "no lighting, no Phong), an approximation; its own parameters are listed as unsupported"
    )
    return False


def _texture_slots(c: _Ctx) -> None:
    """The bound textures and their colour spaces (spec §1.1, §2.14)."""
    for role, pname in TEXTURE_ROLES.items():
        tex = c.v.texture(pname)
        if tex is None:
            continue
        space: ColourSpace = ROLE_COLOUR_SPACE[role]
        if role == "envmap":
            space = "raw" if c.prof.hdr else "sRGB"  # spec §2.14: sRGB read only without HDR
        elif role == "detail":
            space = "raw" if c.v.int("$detailblendmode") == 0 else "sRGB"  # mod2x reads raw
        c.textures[role] = TextureSlot(role, tex, space)


def _fractional_switches(c: _Ctx) -> None:
    """Integer switches written as fractions are read as ints (spec §1.0)."""
    for name in _SWITCHES:
        ev = c.v.get(name)
        if ev is not None and ev.value.kind == "string" and ev.value.number != ev.value.int_value:
            state = "on" if ev.value.int_value else "off"
            c.warn(f"{name} {ev.raw!r} is read as the integer {ev.value.int_value} ({state}) (spec §1.0)")


def _skin_gate(c: _Ctx, is_vlg: bool) -> bool:
    """WantsSkinShader (spec §0): the skin (Phong) path runs."""
    v, prof = c.v, c.prof
    requested = v.flag("$phong")
    bamask_exact = v.int("$basemapalphaphongmask") == 1
    phong = False
    if requested and not is_vlg:
        c.warn(f"$phong is ignored by shader {c.mat.shader_name!r}: only VertexLitGeneric has the Phong path")
    elif requested and prof.dx_level < 90:
        c.warn(f"dx level {prof.dx_level}: VertexLitGeneric falls back to its DX8 version (no Phong)")
    elif requested and not prof.ps_2_b:
        c.warn("no ps_2_b: the skin shader cannot run, $phong is forced to 0 (spec §0)")
    elif requested:
        phong = c.has("lightwarp") or bamask_exact or c.has("bump")
        if not phong:
            c.warn(
                "$phong 1 without $bumpmap, $lightwarptexture or $basemapalphaphongmask 1: the engine "
                "forces $phong 0 and draws no specular at all (spec §0 WantsSkinShader)"
            )
    if v.int("$basemapalphaphongmask") != 0 and not bamask_exact and requested:
        c.warn(
            "$basemapalphaphongmask is not exactly 1: it masks by base alpha, but does not count "
            "for the skin-shader gate (spec §0)"
        )
    return phong


def _fastpath(c: _Ctx, phong: bool, rim_on: bool) -> bool:
    """FASTPATH_NOBUMP (spec §1.2)."""
    if not phong:
        return False
    v, has = c.v, c.has
    albedo_map = has("exponent") and v.flag("$phongalbedotint")
    simple = not (
        has("bump")
        or has("exponent")
        or albedo_map
        or has("phongwarp")
        or rim_on
        or has("detail")
        or v.flag("$selfillum")
        or v.flag("$blendtintbybasealpha")
    )
    if not simple:
        return False
    bamask = v.int("$basemapalphaphongmask") != 0
    return bamask or (has("base") and not _base_vtf_translucent(c.fs, c.textures["base"].path))


def _base_vtf_translucent(fs: FileSource | None, path: str) -> bool:
    """ITexture::IsTranslucent of the base VTF (its ONEBITALPHA/EIGHTBITALPHA flags, spec §2.9).
    A missing or unreadable VTF binds the error texture, which is opaque."""
    if fs is None:
        return False
    try:
        data = fs.read(f"materials/{path}.vtf")
        header = vtf.read_header(data) if data else None
    except ValueError:  # a refused path (PathEscapeError) or a bad header (VTFError)
        return False
    return header is not None and (header.has("ONEBITALPHA") or header.has("EIGHTBITALPHA"))


def _exponent(c: _Ctx, phong: bool, fastpath: bool) -> Exponent:
    """The Phong exponent k (spec §2.5)."""
    v, prof, has_exp = c.v, c.prof, c.has("exponent")
    kc_var = v.get("$phongexponent")
    kc = kc_var.value.number if kc_var is not None and kc_var.value.number > 0 else -1.0
    factor = 0.0
    if v.defined("$phongexponentfactor"):
        if prof.phong_exponent_factor:
            factor = v.float("$phongexponentfactor")
        else:
            c.not_in_profile(
                "$phongexponentfactor",
                f"$phongexponentfactor is not a parameter in profile {prof.name} ({prof.branch} branch); "
                "ignored (spec §0: MP only)",
            )
    if fastpath:
        exponent = Exponent("fastpath", max(factor if factor != 0 else kc, 0.0), factor)
    elif factor != 0:
        exponent = Exponent("factor", math.nan if has_exp else 1.0 + factor, factor)
    elif kc > 0:
        exponent = Exponent("constant", kc, 0.0)
    else:
        exponent = Exponent("texture", math.nan if has_exp else 150.0, 0.0)
    if not phong:
        return exponent
    if kc_var is not None and kc_var.value.number <= 0:
        c.warn(f"$phongexponent {kc_var.raw!r} is not > 0: the exponent comes from the texture (spec §1.1)")
    if exponent.source == "texture" and not has_exp:
        c.warn(
            "no $phongexponent and no $phongexponenttexture: the exponent is 150 (white exponent "
            "texture), not the wiki's default 5 (spec §5)"
        )
    if fastpath and exponent.value == 0:
        c.warn(
            "FASTPATH_NOBUMP with no $phongexponent: exponent 0, pow(L.R, 0) = 1 over the lit side "
            "(spec §1.2, §4.1)"
        )
    if exponent.source == "constant" and has_exp:
        c.warn("$phongexponent overrides the exponent texture's red channel (spec §2.5)")
    return exponent


def _tint(c: _Ctx, phong: bool, fastpath: bool) -> Vec3 | None:
    """The specular tint T; None selects the albedo tint lerp(1, base, e.g) (spec §2.6)."""
    v = c.v
    albedo_map = c.has("exponent") and v.flag("$phongalbedotint")
    tint: Vec3 | None = v.vec3("$phongtint")
    if tint == (0.0, 0.0, 0.0):
        tint = None if albedo_map else vec3_default("$phongtint")  # "[0 0 0]" means unset (spec §4.8)
    elif tint is not None and tint[0] < 0:
        tint = None  # c26.r < 0 selects the albedo-tint branch in the shader
        c.warn("$phongtint with a negative red component selects the albedo-tint branch (spec §2.6)")
    if fastpath:
        if v.defined("$phongtint"):
            c.warn("$phongtint is ignored in FASTPATH_NOBUMP (tint 1) (spec §1.2)")
        tint = (1.0, 1.0, 1.0)
    if phong and albedo_map and tint is not None and not fastpath:
        c.warn(
            "$phongalbedotint 1 has no effect unless $phongtint is [0 0 0]: the tint defaults to "
            "[1 1 1] in the SDK 2013 source (spec §8 Q1)"
        )
    if phong and v.flag("$phongalbedotint") and not c.has("exponent"):
        c.warn("$phongalbedotint needs a $phongexponenttexture (its green channel); ignored (spec §1.1)")
    if v.flag("$invertphongmask"):
        c.warn(
            "$invertphongmask inverts only the envmap mask, never the specular mask, despite the wiki "
            "and its own help text (spec §5)"
        )
    return tint


def _rim_on(c: _Ctx, phong: bool) -> bool:
    """The RIMLIGHT combo (spec §1.1): r_rimlight, $phong and $rimlight."""
    return phong and c.prof.r_rimlight and c.v.flag("$rimlight")


def _rim(c: _Ctx, phong: bool) -> Rim:
    """Rim light constants (spec §2.10)."""
    v, has_exp = c.v, c.has("exponent")
    if not _rim_on(c, phong):
        if v.flag("$rimlight") and not phong:
            c.warn("$rimlight is ignored: the rim light belongs to the Phong (skin) path, which is off")
        return Rim()
    if v.flag("$rimmask") and not has_exp:
        c.warn("$rimmask needs a $phongexponenttexture (its alpha); ignored (spec §1.1)")
    return Rim(
        True,
        max(v.float("$rimlightexponent"), 1.0),
        v.float("$rimlightboost"),
        v.float("$rimmask", 0.0) if (has_exp and v.flag("$rimmask")) else 0.0,
    )


def _diffuse(c: _Ctx, phong: bool) -> tuple[bool, float]:
    """(half_lambert, luminance_phong_mask): spec §0 (plain path: $halflambert), §1.1 (skin path:
    forced on), §6 (later branches: $phongdisablehalflambert, $basemapluminancephongmask)."""
    v, prof = c.v, c.prof
    half_lambert = True if phong else v.flag("$halflambert")
    if v.defined("$phongdisablehalflambert"):
        if prof.disable_half_lambert:
            half_lambert = half_lambert and not (phong and v.flag("$phongdisablehalflambert"))
        else:
            c.not_in_profile(
                "$phongdisablehalflambert",
                f"$phongdisablehalflambert is not in profile {prof.name}: half-Lambert is always on "
                "in SDK 2013 (spec §1.1, §6)",
            )
    if phong and v.defined("$halflambert") and not v.flag("$halflambert"):
        c.warn("$halflambert 0 is ignored by the Phong path: half-Lambert is always on (spec §1.1)")
    luminance = 0.0
    if v.defined("$basemapluminancephongmask"):
        if prof.luminance_phong_mask:
            luminance = 1.0 if v.flag("$basemapluminancephongmask") else 0.0
        else:
            c.not_in_profile(
                "$basemapluminancephongmask",
                f"$basemapluminancephongmask is not in profile {prof.name} (SDK 2013 has no luminance "
                "mask; a later-branch parameter, spec §6); ignored",
            )
    _later_branch_only(c)
    return half_lambert, luminance


def _later_branch_only(c: _Ctx) -> None:
    """Parameters no inspected SDK 2013 source has (spec §1.1, §6, §8 Q10)."""
    if c.v.defined("$phongalbedoboost"):
        c.not_in_profile(
            "$phongalbedoboost",
            "$phongalbedoboost does not exist in SDK 2013 or [RD] (a CS:GO-era parameter, formula "
            "unknown, spec §8 Q10); ignored",
        )
    if c.v.defined("$ambientocclusion"):
        c.not_in_profile(
            "$ambientocclusion",
            "$ambientocclusion is not in SDK 2013 (ambient occlusion is hard-coded off, spec §1.1); ignored",
        )
    if c.prof.branch == "rd":
        c.warn(
            "profile rd: the later branch's equations differ from SDK 2013 (spec §6: the base-alpha mask "
            "keeps the normal map, tint before Fresnel, rim untinted); only its parameters are resolved"
        )


def _selfillum(c: _Ctx) -> SelfIllum | None:
    """Self-illumination constants (spec §2.9); the opaque-base rule is ``apply_texture_rules``."""
    v = c.v
    if not v.flag("$selfillum"):
        return None
    return SelfIllum(v.vec3("$selfillumtint"), v.flag("$selfillumfresnel"), v.vec3("$selfillumfresnelminmaxexp"))


def _envmap(c: _Ctx, phong: bool) -> EnvMap | None:
    """Envmap constants (spec §2.11; ENV_MAP_SCALE §2.12)."""
    if not c.has("envmap"):
        return None
    v = c.v
    if c.textures["envmap"].path == "env_cubemap":
        c.warn("$envmap env_cubemap is the map's nearest cubemap (no file; supply one to preview it)")
    if phong:
        for p in ("$envmapmask", "$envmapcontrast", "$envmapsaturation", "$basealphaenvmapmask"):
            if v.defined(p):
                c.warn(f"{p} is not used by the skin (Phong) path (spec §1.1)")
    return EnvMap(v.vec3("$envmaptint"), v.float("$envmapfresnel"), v.flag("$normalmapalphaenvmapmask"),
                  c.prof.env_map_scale)


def _albedo(c: _Ctx) -> tuple[Vec3, float]:
    """M = (gamma table of $color ⊙ $color2, clamp($alpha, 0, 1)) (spec §2.8, §2.14)."""
    c1, c2 = c.v.vec3("$color"), c.v.vec3("$color2")
    color = (
        gamma_to_linear_table(c1[0] * c2[0]),
        gamma_to_linear_table(c1[1] * c2[1]),
        gamma_to_linear_table(c1[2] * c2[2]),
    )
    return color, min(max(c.v.float("$alpha"), 0.0), 1.0)


def _alpha_test_reference(value: float) -> float:
    """Only a reference > 0 is set; otherwise the default shadow state's 0.7 holds (spec §2.12)."""
    return value if value > 0.0 else float_default("$alphatestreference")


def _opacity(c: _Ctx, phong: bool) -> dict[str, bool | float]:
    """Blending, alpha test and culling (spec §2.12, §4.7): none set means opaque."""
    v = c.v
    if phong and v.flag("$vertexalpha"):
        c.warn("$vertexalpha is requested in the vertex format but never read by the skin shader (spec §1.1)")
    return {
        "translucent": v.flag("$translucent"),
        "alpha_test": v.flag("$alphatest"),
        "alpha_test_reference": _alpha_test_reference(v.float("$alphatestreference")),
        "additive": v.flag("$additive"),
        "nocull": v.flag("$nocull"),
        "vertex_alpha": v.flag("$vertexalpha"),
    }


def _detail(c: _Ctx) -> Detail | None:
    """The detail texture's TextureCombine constants (spec §2.9, §2.14)."""
    if not c.has("detail"):
        return None
    v = c.v
    return Detail(v.float("$detailscale"), v.int("$detailblendmode"), v.float("$detailblendfactor"),
                  v.vec3("$detailtint"))


def _unknown_keys(c: _Ctx, is_vlg: bool) -> None:
    """Keys no stage honoured: unsupported, or (VertexLitGeneric) no shader variable at all."""
    mat, unsupported = c.mat, c.unsupported
    if is_vlg:
        # variables that proxies read or write are the material's own scratch space, not typos
        proxy_vars = {re.sub(r"\[\d+\]$", "", val.strip().lower()) for p in mat.proxies for val in p.params.values()}
        for name, ev in mat.vars.items():
            if name in HONOURED or name in INERT or name in unsupported:
                continue
            if name in VLG_PARAMS:
                unsupported.append(name)
            elif name not in proxy_vars:
                c.warn(
                    f"{ev.source}: {name} is not a VertexLitGeneric parameter: no shader reads it "
                    "(a variable for proxies, another shader's key, or a typo?)"
                )
        unsupported.extend(n for n in mat.flags if n not in HONOURED and n not in INERT)
    else:
        resolved = HONOURED_EVERY_SHADER | INERT
        unsupported.extend(n for n in mat.vars if n not in resolved and n not in unsupported)
        unsupported.extend(n for n in mat.flags if n not in resolved)
    if any(p.is_block for p in mat.proxies):
        from .proxies import TRANSLATED

        others = [p.name for p in mat.proxies if p.is_block and p.name.lower() not in TRANSLATED]
        if others:
            unsupported.append("Proxies: " + ", ".join(others))
            c.warn("Proxies not translated to drivers: values they write at draw time are not applied: "
                   + ", ".join(others))


def _effective_params(mat: EvaluatedMaterial, is_vlg: bool) -> dict[str, Param]:
    """Every evaluated variable with its source, plus the runtime defaults (spec §1.0)."""
    params: dict[str, Param] = {}
    texture_params = set(TEXTURE_ROLES.values())
    for name, ev in list(mat.vars.items()) + list(mat.flags.items()):
        value: float | tuple[float, ...] | str
        if name in texture_params and ev.value.kind == "string":
            value = normalise_texture_path(ev.raw)
        elif ev.value.kind == "vector":
            n = 3 if name in _VEC3 else max(ev.value.components, 1)
            value = tuple(ev.value.vector[:n])
        elif ev.value.kind == "matrix":
            value = ev.raw
        elif ev.raw.strip() and _numeric(ev.raw):
            value = float(ev.value.number)
        else:
            value = ev.raw
        params[name] = Param(value, ev.source)
    if is_vlg:
        for name, default in _RUNTIME_DEFAULTS.items():
            params.setdefault(name, Param(default, "default (runtime)"))
    return params


def _numeric(raw: str) -> bool:
    _, end = c_atof(raw)
    return end > 0 and not raw[end:].strip()


# --- the pipeline --------------------------------------------------------------------------------


def resolve(mat: EvaluatedMaterial, fs: FileSource | None = None) -> SourceMaterial:
    """The engine-effective constants of an evaluated material (spec §0, §1, §7), stage by stage."""
    c = _Ctx(mat, mat.profile, fs, _Vars(mat), warnings=list(mat.warnings))
    is_vlg = _choose_shader(c)
    _texture_slots(c)
    _fractional_switches(c)
    phong = _skin_gate(c, is_vlg)
    fastpath = _fastpath(c, phong, _rim_on(c, phong))
    exponent = _exponent(c, phong, fastpath)
    tint = _tint(c, phong, fastpath)
    rim = _rim(c, phong)
    half_lambert, luminance = _diffuse(c, phong)
    envmap = _envmap(c, phong)
    selfillum = _selfillum(c)
    color, alpha = _albedo(c)
    opacity = _opacity(c, phong)
    detail = _detail(c)
    _unknown_keys(c, is_vlg)
    v = c.v
    return SourceMaterial(
        path=mat.path,
        shader=mat.shader,
        profile=c.prof.name,
        phong=phong,
        fastpath=fastpath,
        exponent=exponent,
        boost=v.float("$phongboost"),
        fresnel_ranges=v.vec3("$phongfresnelranges"),
        tint=tint,
        basemap_alpha_phong_mask=v.int("$basemapalphaphongmask") != 0,
        invert_phong_mask=v.flag("$invertphongmask"),
        half_lambert=half_lambert,
        luminance_phong_mask=luminance,
        rim=rim,
        envmap=envmap,
        selfillum=selfillum,
        blend_tint_by_base_alpha=v.flag("$blendtintbybasealpha"),
        blend_tint_color_over_base=v.float("$blendtintcoloroverbase"),
        color=color,
        alpha=alpha,
        translucent=bool(opacity["translucent"]),
        alpha_test=bool(opacity["alpha_test"]),
        alpha_test_reference=float(opacity["alpha_test_reference"]),
        additive=bool(opacity["additive"]),
        nocull=bool(opacity["nocull"]),
        vertex_alpha=bool(opacity["vertex_alpha"]),
        detail=detail,
        textures=MappingProxyType(c.textures),
        params=MappingProxyType(_effective_params(mat, is_vlg)),
        warnings=tuple(dict.fromkeys(c.warnings)),
        unsupported=tuple(dict.fromkeys(c.unsupported)),
        proxies=tuple(ProxySpec(p.name, tuple(p.params.items()), p.line) for p in mat.proxies if p.is_block),
    )


# --- init-time rules on the decoded textures -----------------------------------------------------

_ALPHA_FLAGS = vtf.FLAG["ONEBITALPHA"] | vtf.FLAG["EIGHTBITALPHA"]


def texture_is_translucent(tex: Texture | None) -> bool:
    """ITexture::IsTranslucent: the VTF has ONEBITALPHA or EIGHTBITALPHA (spec §2.9). A stand-in
    (the error texture included) is opaque; a loose image counts as translucent when its alpha is
    below 1 anywhere, as vtex would flag it when compiling the VTF."""
    if tex is None or tex.stand_in:
        return False
    if tex.source_file.lower().endswith(".vtf"):
        return bool(tex.flags & _ALPHA_FLAGS)
    return bool((tex.pixels[..., 3] < 1.0).any())


def apply_texture_rules(material: SourceMaterial, textures: Mapping[str, Texture]) -> SourceMaterial:
    """spec §2.9, first bullet (InitSkin_DX9): on an opaque base texture the engine clears
    ``$selfillum`` unless ``$selfillumfresnel`` or ``$selfillummask`` is set, and always clears
    ``$basealphaenvmapmask``. Returns ``material`` itself when nothing changes."""
    if material.shader != SKIN_SHADER or texture_is_translucent(textures.get("base")):
        return material
    note = "cleared: the base texture is opaque (spec §2.9)"
    params = dict(material.params)
    warnings = list(material.warnings)
    selfillum = si = material.selfillum
    if si is not None and not si.fresnel and not material.has("selfillummask"):
        selfillum = None
        params["$selfillum"] = Param(0.0, note)
        warnings.append("$selfillum is cleared: the base texture has no alpha and there is no $selfillumfresnel "
                        "or $selfillummask (spec §2.9)")
    bae = params.get("$basealphaenvmapmask")
    if bae is not None and bae.source != note and bae.value not in (0.0, "0"):
        params["$basealphaenvmapmask"] = Param(0.0, note)
    if params == dict(material.params) and selfillum is si:
        return material
    return replace(material, selfillum=selfillum, params=MappingProxyType(params),
                   warnings=tuple(dict.fromkeys(warnings)))


def read_material(
    path: str | Path,
    *,
    roots: Sequence[str | Path] = (),
    game: str | Path | None = None,
    profile: str | Profile = "sdk2013-mp",
    fs: FileSource | None = None,
) -> SourceMaterial:
    """Read one VMT and resolve it for ``profile``; includes and textures through the game file system.

    Raises ``VMTSyntaxError`` (file:line:col) for a file the engine could not use at all, and
    ``VMTIncludeError`` for a patch/#base include that cannot be followed (both SourcePhongError).
    Anything the engine would still draw gives a best-effort material with ``warnings``.
    """
    if fs is None:
        from .filesystem import GameFileSystem

        fs = GameFileSystem.for_vmt(path, roots=roots, game=game)
    mat = read_vmt(path, fs=fs, profile=get_profile(profile))
    return resolve(mat, fs)
