"""Resolution: the evaluated VMT variables to the constants the skin shader uses (spec §1, §7).

``read_material(path)`` is the public entry point: read + evaluate (``vmt.py``) + resolve into
the frozen ``SourceMaterial``. Defaults are the *runtime* ones of the C++ code (spec §1.0), never
the SHADER_PARAM help defaults; switches are ``int(value) != 0`` (spec §1.0: ``0.9`` is off).
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Sequence
from pathlib import Path
from types import MappingProxyType

from .param_table import float_default, runtime_defaults, vec3_default
from .params import (
    ROLE_COLOUR_SPACE,
    EnvMap,
    Exponent,
    Param,
    ProxySpec,
    Rim,
    SelfIllum,
    SourceMaterial,
    TextureSlot,
    Vec3,
)
from .profiles import Profile, get_profile
from .vmt import EffectiveVar, EvaluatedMaterial, normalise_texture_path, read_vmt

__all__ = ["TEXTURE_ROLES", "gamma_to_linear_table", "read_material", "resolve"]

PHONG_SHADERS = frozenset({"vertexlitgeneric"})

# role -> VMT parameter (spec §1.1)
TEXTURE_ROLES: dict[str, str] = {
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
    $blendtintbybasealpha $blendtintcoloroverbase""".split()
)

# what SourceMaterial carries (or what deliberately has no visual effect on shading)
HONOURED = frozenset(
    """$basetexture $bumpmap $phongexponenttexture $lightwarptexture $phongwarptexture $envmap
    $selfillummask $phong $phongexponent $phongexponentfactor $phongboost $phongfresnelranges
    $phongtint $phongalbedotint $basemapalphaphongmask $invertphongmask $rimlight $rimlightexponent
    $rimlightboost $rimmask $envmaptint $envmapfresnel $normalmapalphaenvmapmask $selfillum
    $selfillumtint $selfillumfresnel $selfillumfresnelminmaxexp $blendtintbybasealpha
    $blendtintcoloroverbase $color $color2 $alpha $alphatest $translucent $halflambert
    $basemapluminancephongmask $phongdisablehalflambert""".split()
)
INERT = frozenset(
    "$model $surfaceprop $nodecal $decal $keywords $flags $flags_defined $flags2 $flags_defined2 "
    "$softwareskin $use_in_fillrate_mode $debug".split()
)
# skin-path parameters that are integer switches (spec §1.0)
SWITCHES = (
    "$phong",
    "$basemapalphaphongmask",
    "$invertphongmask",
    "$phongalbedotint",
    "$rimlight",
    "$rimmask",
    "$selfillumfresnel",
    "$blendtintbybasealpha",
)
_VEC3 = {
    "$phongfresnelranges",
    "$phongtint",
    "$envmaptint",
    "$selfillumtint",
    "$color",
    "$color2",
    "$selfillumfresnelminmaxexp",
    "$detailtint",
}
_RUNTIME_DEFAULTS = runtime_defaults()  # spec §1.0, from the parameter table
_ONEBITALPHA, _EIGHTBITALPHA = 0x1000, 0x2000


def gamma_to_linear_table(c: float) -> float:
    """spec §2.14: the 256-entry GammaToLinear table ($color, $color2)."""
    if c > 1.0:
        return c
    if c >= 0.95:
        return 1.0
    if c < 0.0:
        return 0.0
    return (round(c * 255.0) / 255.0) ** 2.2


class _Vars:
    """Typed access to the evaluated variables, with the engine's undefined-var semantics."""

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

    def float(self, name: str, default: float) -> float:
        v = self.get(name)
        return default if v is None else v.value.number

    def vec3(self, name: str, default: Vec3) -> Vec3:
        v = self.get(name)
        return default if v is None else v.value.vec3()


def _base_translucent(fs, path: str | None) -> bool:
    """ITexture::IsTranslucent of the base texture: the VTF's ONEBITALPHA/EIGHTBITALPHA flags."""
    if fs is None or path is None:
        return False
    try:
        data = fs.read(f"materials/{path}.vtf")
    except ValueError:
        return False
    if not data or len(data) < 24 or data[:4] != b"VTF\0":
        return False  # missing: the engine binds its (opaque) error texture
    (flags,) = struct.unpack_from("<I", data, 20)
    return bool(flags & (_ONEBITALPHA | _EIGHTBITALPHA))


def resolve(mat: EvaluatedMaterial, fs=None) -> SourceMaterial:
    """The engine-effective constants of an evaluated material (spec §0, §1, §7)."""
    prof: Profile = mat.profile
    v = _Vars(mat)
    warnings = list(mat.warnings)
    warn = warnings.append
    unsupported: list[str] = []
    shader = mat.shader
    is_vlg = shader in PHONG_SHADERS

    # --- textures ---
    textures: dict[str, TextureSlot] = {}
    for role, pname in TEXTURE_ROLES.items():
        tex = v.texture(pname)
        if tex is None:
            continue
        space = ROLE_COLOUR_SPACE[role]
        if role == "envmap":
            space = "raw" if prof.hdr else "sRGB"  # spec §2.14: sRGB read only without HDR
        elif role == "detail":
            space = "raw" if v.int("$detailblendmode") == 0 else "sRGB"  # mod2x reads raw
        textures[role] = TextureSlot(role, tex, space)  # type: ignore[arg-type]
    has = textures.__contains__

    # --- integer switches written as fractions (spec §1.0) ---
    for name in SWITCHES + ("$selfillum", "$translucent", "$alphatest", "$normalmapalphaenvmapmask"):
        ev = v.get(name)
        if ev is not None and ev.value.kind == "string" and ev.value.number != ev.value.int_value:
            warn(
                f"{name} {ev.raw!r} is read as the integer {ev.value.int_value} "
                f"({'on' if ev.value.int_value else 'off'}) (spec §1.0)"
            )

    # --- the skin-shader gate (spec §0 WantsSkinShader) ---
    phong_requested = v.flag("$phong")
    bamask_exact = v.int("$basemapalphaphongmask") == 1
    phong = False
    if phong_requested and not is_vlg:
        warn(f"$phong is ignored by shader {mat.shader_name!r}: only VertexLitGeneric has the Phong path")
    elif phong_requested and prof.dx_level < 90:
        warn(f"dx level {prof.dx_level}: VertexLitGeneric falls back to its DX8 version (no Phong)")
    elif phong_requested and not prof.ps_2_b:
        warn("no ps_2_b: the skin shader cannot run, $phong is forced to 0 (spec §0)")
    elif phong_requested:
        phong = has("lightwarp") or bamask_exact or has("bump")
        if not phong:
            warn(
                "$phong 1 without $bumpmap, $lightwarptexture or $basemapalphaphongmask 1: the engine "
                "forces $phong 0 and draws no specular at all (spec §0 WantsSkinShader)"
            )

    bamask = v.int("$basemapalphaphongmask") != 0
    if bamask and not bamask_exact and phong_requested:
        warn(
            "$basemapalphaphongmask is not exactly 1: it masks by base alpha, but does not count "
            "for the skin-shader gate (spec §0)"
        )
    has_exp = has("exponent")
    albedo_map = has_exp and v.flag("$phongalbedotint")
    rim_on = phong and prof.r_rimlight and v.flag("$rimlight")
    selfillum_on = v.flag("$selfillum")
    blendtint = v.flag("$blendtintbybasealpha")
    translucent = v.flag("$translucent")

    # --- FASTPATH_NOBUMP (spec §1.2) ---
    fastpath = False
    if phong:
        simple = not (
            has("bump")
            or has_exp
            or albedo_map
            or has("phongwarp")
            or rim_on
            or has("detail")
            or selfillum_on
            or blendtint
        )
        fastpath = simple and (bamask or (has("base") and not _base_translucent(fs, textures["base"].path)))

    # --- exponent (spec §2.5) ---
    kc_var = v.get("$phongexponent")
    kc = kc_var.value.number if kc_var is not None and kc_var.value.number > 0 else -1.0
    factor = 0.0
    fvar = v.get("$phongexponentfactor")
    if fvar is not None:
        if prof.phong_exponent_factor:
            factor = fvar.value.number
        else:
            warn(
                f"$phongexponentfactor is not a parameter in profile {prof.name} ({prof.branch} branch); "
                "ignored (spec §0: MP only)"
            )
            unsupported.append("$phongexponentfactor")
    if fastpath:
        c = factor if factor != 0 else kc
        exponent = Exponent("fastpath", max(c, 0.0), factor)
    elif factor != 0:
        exponent = Exponent("factor", math.nan if has_exp else 1.0 + factor, factor)
    elif kc > 0:
        exponent = Exponent("constant", kc, 0.0)
    else:
        exponent = Exponent("texture", math.nan if has_exp else 150.0, 0.0)
    if phong:
        if kc_var is not None and kc_var.value.number <= 0:
            warn(f"$phongexponent {kc_var.raw!r} is not > 0: the exponent comes from the texture (spec §1.1)")
        if exponent.source == "texture" and not has_exp:
            warn(
                "no $phongexponent and no $phongexponenttexture: the exponent is 150 (white exponent "
                "texture), not the wiki's default 5 (spec §5)"
            )
        if fastpath and exponent.value == 0:
            warn(
                "FASTPATH_NOBUMP with no $phongexponent: exponent 0, pow(L.R, 0) = 1 over the lit side "
                "(spec §1.2, §4.1)"
            )
        if exponent.source == "constant" and has_exp:
            warn("$phongexponent overrides the exponent texture's red channel (spec §2.5)")

    # --- boost, Fresnel ranges, tint (spec §2.6, §7) ---
    boost = v.float("$phongboost", float_default("$phongboost"))
    ranges = v.vec3("$phongfresnelranges", vec3_default("$phongfresnelranges"))
    tint: Vec3 | None = v.vec3("$phongtint", vec3_default("$phongtint"))
    if tint == (0.0, 0.0, 0.0):
        tint = None if albedo_map else (1.0, 1.0, 1.0)  # "[0 0 0]" means unset (spec §4.8)
    elif tint[0] < 0:
        tint = None  # c26.r < 0 selects the albedo-tint branch in the shader
        warn("$phongtint with a negative red component selects the albedo-tint branch (spec §2.6)")
    if fastpath:
        if v.defined("$phongtint"):
            warn("$phongtint is ignored in FASTPATH_NOBUMP (tint 1) (spec §1.2)")
        tint = (1.0, 1.0, 1.0)
    if phong and albedo_map and tint is not None and not fastpath:
        warn(
            "$phongalbedotint 1 has no effect unless $phongtint is [0 0 0]: the tint defaults to "
            "[1 1 1] in the SDK 2013 source (spec §8 Q1)"
        )
    if phong and v.flag("$phongalbedotint") and not has_exp:
        warn("$phongalbedotint needs a $phongexponenttexture (its green channel); ignored (spec §1.1)")
    if v.defined("$invertphongmask") and v.flag("$invertphongmask"):
        warn(
            "$invertphongmask inverts only the envmap mask, never the specular mask, despite the wiki "
            "and its own help text (spec §5)"
        )

    # --- rim (spec §2.10) ---
    if rim_on:
        rim = Rim(
            True,
            max(v.float("$rimlightexponent", float_default("$rimlightexponent")), 1.0),
            v.float("$rimlightboost", float_default("$rimlightboost")),
            v.float("$rimmask", 0.0) if (has_exp and v.flag("$rimmask")) else 0.0,
        )
        if v.flag("$rimmask") and not has_exp:
            warn("$rimmask needs a $phongexponenttexture (its alpha); ignored (spec §1.1)")
    else:
        rim = Rim()
        if v.flag("$rimlight") and not phong:
            warn("$rimlight is ignored: the rim light belongs to the Phong (skin) path, which is off")

    # --- half-Lambert, later-branch parameters (spec §1.1, §6) ---
    half_lambert = True
    if v.defined("$phongdisablehalflambert"):
        if prof.disable_half_lambert:
            half_lambert = not v.flag("$phongdisablehalflambert")
        else:
            warn(
                f"$phongdisablehalflambert is not in profile {prof.name}: half-Lambert is always on "
                "in SDK 2013 (spec §1.1, §6)"
            )
            unsupported.append("$phongdisablehalflambert")
    if phong and v.defined("$halflambert") and not v.flag("$halflambert"):
        warn("$halflambert 0 is ignored by the Phong path: half-Lambert is always on (spec §1.1)")
    luminance = 0.0
    if v.defined("$basemapluminancephongmask"):
        if prof.luminance_phong_mask:
            luminance = 1.0 if v.flag("$basemapluminancephongmask") else 0.0
        else:
            warn(
                f"$basemapluminancephongmask is not in profile {prof.name} (SDK 2013 has no luminance "
                "mask; a later-branch parameter, spec §6); ignored"
            )
            unsupported.append("$basemapluminancephongmask")
    if v.defined("$phongalbedoboost"):
        warn(
            "$phongalbedoboost does not exist in SDK 2013 or [RD] (a CS:GO-era parameter, formula "
            "unknown, spec §8 Q10); ignored"
        )
        unsupported.append("$phongalbedoboost")
    if v.defined("$ambientocclusion"):
        warn("$ambientocclusion is not in SDK 2013 (ambient occlusion is hard-coded off, spec §1.1); ignored")
        unsupported.append("$ambientocclusion")
    if prof.branch == "rd":
        warn(
            "profile rd: the later branch's equations differ from SDK 2013 (spec §6: the base-alpha mask "
            "keeps the normal map, tint before Fresnel, rim untinted); only its parameters are resolved"
        )

    # --- envmap, self-illumination (spec §2.9, §2.11) ---
    envmap = None
    if has("envmap"):
        envmap = EnvMap(
            v.vec3("$envmaptint", vec3_default("$envmaptint")),
            v.float("$envmapfresnel", float_default("$envmapfresnel")),
            v.flag("$normalmapalphaenvmapmask"),
            prof.env_map_scale,
        )
        if textures["envmap"].path == "env_cubemap":
            warn("$envmap env_cubemap is the map's nearest cubemap (no file; supply one to preview it)")
        if phong:
            for p in ("$envmapmask", "$envmapcontrast", "$envmapsaturation", "$basealphaenvmapmask"):
                if v.defined(p):
                    warn(f"{p} is not used by the skin (Phong) path (spec §1.1)")
    selfillum = None
    if selfillum_on:
        selfillum = SelfIllum(
            v.vec3("$selfillumtint", vec3_default("$selfillumtint")),
            v.flag("$selfillumfresnel"),
            v.vec3("$selfillumfresnelminmaxexp", vec3_default("$selfillumfresnelminmaxexp")),
        )

    # --- $color, $alpha (spec §2.8, §2.14) ---
    c1 = v.vec3("$color", vec3_default("$color"))
    c2 = v.vec3("$color2", vec3_default("$color2"))
    color = tuple(gamma_to_linear_table(a * b) for a, b in zip(c1, c2, strict=True))
    alpha = min(max(v.float("$alpha", float_default("$alpha")), 0.0), 1.0)

    # --- unsupported / unknown keys ---
    if is_vlg:
        known = VLG_PARAMS | {"$phongexponentfactor"}
        # variables that proxies read or write are the material's own scratch space, not typos
        proxy_vars = {re.sub(r"\[\d+\]$", "", val.strip().lower()) for p in mat.proxies for val in p.params.values()}
        for name, ev in mat.vars.items():
            if name in HONOURED or name in INERT:
                continue
            if name not in known:
                if name in proxy_vars or name in unsupported:
                    continue
                warn(
                    f"{ev.source}: {name} is not a VertexLitGeneric parameter: no shader reads it "
                    "(a variable for proxies, another shader's key, or a typo?)"
                )
            elif name not in unsupported:
                unsupported.append(name)
        for name in mat.flags:
            if name not in HONOURED and name not in INERT:
                unsupported.append(name)
    else:
        resolved_anyway = {"$basetexture", "$color", "$color2", "$alpha"}
        unsupported.extend(n for n in mat.vars if n not in INERT | resolved_anyway and n not in unsupported)
        unsupported.extend(n for n in mat.flags if n not in INERT)
        warn(f"shader {mat.shader_name!r} is not VertexLitGeneric: only its base texture and $color are resolved")
    if any(p.is_block for p in mat.proxies):
        from .proxies import TRANSLATED

        others = [p.name for p in mat.proxies if p.is_block and p.name.lower() not in TRANSLATED]
        if others:
            unsupported.append("Proxies: " + ", ".join(others))
            warn("Proxies not translated to drivers: values they write at draw time are not applied: "
                 + ", ".join(others))

    # --- effective params with their sources ---
    params: dict[str, Param] = {}
    for name, ev in list(mat.vars.items()) + list(mat.flags.items()):
        if name in TEXTURE_ROLES.values() and ev.value.kind == "string":
            value: float | tuple[float, ...] | str = normalise_texture_path(ev.raw)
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

    return SourceMaterial(
        path=mat.path,
        shader=shader,
        profile=prof.name,
        phong=phong,
        fastpath=fastpath,
        exponent=exponent,
        boost=boost,
        fresnel_ranges=ranges,
        tint=tint,
        basemap_alpha_phong_mask=bamask,
        invert_phong_mask=v.flag("$invertphongmask"),
        half_lambert=half_lambert,
        luminance_phong_mask=luminance,
        rim=rim,
        envmap=envmap,
        selfillum=selfillum,
        blend_tint_by_base_alpha=blendtint,
        blend_tint_color_over_base=v.float("$blendtintcoloroverbase", float_default("$blendtintcoloroverbase")),
        color=color,  # type: ignore[arg-type]
        alpha=alpha,
        alpha_test=v.flag("$alphatest"),
        translucent=translucent,
        textures=MappingProxyType(textures),
        params=MappingProxyType(params),
        warnings=tuple(dict.fromkeys(warnings)),
        unsupported=tuple(dict.fromkeys(unsupported)),
        proxies=tuple(ProxySpec(p.name, tuple(p.params.items()), p.line) for p in mat.proxies if p.is_block),
    )


def _numeric(raw: str) -> bool:
    from .vmt import c_atof

    _, end = c_atof(raw)
    return end > 0 and not raw[end:].strip()


def read_material(
    path: str | Path,
    *,
    roots: Sequence[str | Path] = (),
    game: str | Path | None = None,
    profile: str | Profile = "sdk2013-mp",
    fs=None,
) -> SourceMaterial:
    """Read one VMT and resolve it for ``profile``; includes and textures through the game file system.

    Raises ``VMTSyntaxError`` (file:line:col) for a file the engine could not use at all, and
    ``VMTIncludeError`` for a patch/#base include that cannot be followed. Anything the engine
    would still draw gives a best-effort material with ``warnings``.
    """
    if fs is None:
        from .filesystem import GameFileSystem

        fs = GameFileSystem.for_vmt(path, roots=roots, game=game)
    mat = read_vmt(path, fs=fs, profile=get_profile(profile))
    return resolve(mat, fs)
