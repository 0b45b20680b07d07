"""The parameter table: every ``$parameter`` the resolver honours, once.

Each row gives the VMT name, its type, the **runtime** default (spec §1.0: the C++ ``InitParams``
value, never the SHADER_PARAM help default), the clamp the C++ or shader applies, the profiles
where it exists, the spec section, the ``SourceMaterial`` field it resolves into and, where it
has one, the input of the "Source Phong" node group it feeds. The resolver's defaults, the
``SourceMaterial`` defaults and the proxies' target types read this table; ``docs/parameters.md``
is generated from it::

    python -m source_phong_addon.core.param_table --markdown > docs/parameters.md
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal

from .profiles import PROFILES, Profile

__all__ = [
    "FRESNEL_RANGES_DEFAULT",
    "MAX_LIGHTS",
    "PARAMETERS",
    "ParamSpec",
    "by_name",
    "default",
    "markdown",
    "profiles_of",
    "proxy_target",
    "runtime_defaults",
]

ParamType = Literal["bool", "int", "float", "vec3", "texture", "flag", "string"]
Scope = Literal["all", "vlg", "skin", "plain"]  # every shader / VertexLitGeneric / skin path / plain VLG path

MAX_LIGHTS = 4  # spec §3: NUM_LIGHTS is a dynamic combo 0..4 on ps_2_b
FRESNEL_RANGES_DEFAULT = (0.0, 0.5, 1.0)  # spec §1.1: constant initialised to the encoding of (0, 0.5, 1)
WHITE3 = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class ParamSpec:
    """One VMT parameter (see the module docstring)."""

    name: str  # lower case, with the "$"
    type: ParamType
    default: float | tuple[float, ...] | str | None  # runtime default; None: undefined has a meaning (see note)
    spec: str  # section of source_phong_spec.md (or vmt_semantics.md / the contract)
    field: str = ""  # the SourceMaterial field it resolves into ("" = read only by another rule)
    clamp: str = ""  # what the engine does to the value
    scope: Scope = "skin"
    feature: str = ""  # a Profile switch the parameter needs ("" = every profile)
    group_input: str = ""  # the "Source Phong" node-group input it feeds
    note: str = ""

    @property
    def is_switch(self) -> bool:
        """Read as ``int(value) != 0`` (spec §1.0)."""
        return self.type in ("bool", "int", "flag")


_P = ParamSpec
PARAMETERS: tuple[ParamSpec, ...] = (
    # --- textures (spec §1.1, colour spaces §2.14) ---
    _P("$basetexture", "texture", None, "§2.14", "textures['base']", scope="all", group_input="Base Color",
       note="sRGB; white (1,1,1,1) when absent (spec §7 step 1)"),
    _P("$bumpmap", "texture", None, "§1.1", "textures['bump']", scope="vlg", group_input="Normal",
       note="raw; absent: TEXTURE_NORMALMAP_FLAT (127,127,255), alpha 1"),
    _P("$phongexponenttexture", "texture", None, "§1.1", "textures['exponent']", group_input="Exponent Map",
       note="raw; R exponent, G albedo tint, A rim mask; absent: TEXTURE_WHITE"),
    _P("$lightwarptexture", "texture", None, "§2.4", "textures['lightwarp']", note="raw; also opens the skin gate"),
    _P("$phongwarptexture", "texture", None, "§2.7", "textures['phongwarp']", note="raw; 2D lookup at (s, F)"),
    _P("$envmap", "texture", None, "§2.11", "textures['envmap']", scope="vlg",
       note="sRGB only without HDR (spec §2.14)"),
    _P("$selfillummask", "texture", None, "§2.9", "textures['selfillummask']", group_input="Selfillum Mask",
       note="raw, per RGB channel"),
    _P("$detail", "texture", None, "§2.9, §2.14", "textures['detail']", scope="all",
       note="raw for mod2x (mode 0), sRGB otherwise"),
    # --- the skin-path gate (spec §0) ---
    _P("$phong", "bool", 0, "§0, §1.1", "phong", clamp="int != 0; needs a bump map, light warp or "
       "$basemapalphaphongmask 1", scope="vlg"),
    _P("$basemapalphaphongmask", "int", 0, "§1.1, §2.2", "basemap_alpha_phong_mask",
       clamp="int != 0 (only exactly 1 opens the gate)", note="mask = base alpha, normal flat"),
    # --- exponent (spec §2.5) ---
    _P("$phongexponent", "float", None, "§1.1, §2.5", "exponent", clamp="only > 0 counts",
       group_input="Phong Exponent", note="undefined or <= 0: 1 + 149 R of the exponent texture (150 without one)"),
    _P("$phongexponentfactor", "float", 0.0, "§0, §2.5", "exponent.factor", clamp="0 = off",
       feature="phong_exponent_factor", group_input="Phong Exponent Factor", note="exponent = 1 + factor R"),
    # --- boost, Fresnel, tint (spec §2.3, §2.6, §2.8) ---
    _P("$phongboost", "float", 1.0, "§1.1, §2.8", "boost", clamp="none (negative passes)",
       group_input="Phong Boost"),
    _P("$phongfresnelranges", "vec3", FRESNEL_RANGES_DEFAULT, "§1.1, §2.3", "fresnel_ranges",
       clamp="none; a scalar fills all three", group_input="Fresnel Ranges"),
    _P("$phongtint", "vec3", WHITE3, "§1.1, §2.6", "tint", clamp="raw; [0 0 0] means unset",
       group_input="Phong Tint", note="None (albedo tint) when unset and an albedo-tint map exists"),
    _P("$phongalbedotint", "bool", 0, "§1.1, §8 Q1", "tint", clamp="int != 0; needs an exponent texture"),
    _P("$invertphongmask", "int", 0, "§1.1, §5", "invert_phong_mask", note="inverts only the envmap mask"),
    # --- rim (spec §2.10) ---
    _P("$rimlight", "bool", 0, "§1.1, §2.10", "rim.enabled", clamp="int != 0, and r_rimlight and $phong"),
    _P("$rimlightexponent", "float", 4.0, "§1.1, §2.10", "rim.exponent", clamp="max(v, 1)",
       group_input="Rim Exponent"),
    _P("$rimlightboost", "float", 1.0, "§1.1, §2.10", "rim.boost", clamp="none; ambient-cube part only",
       group_input="Rim Boost"),
    _P("$rimmask", "bool", 0.0, "§1.1, §2.10", "rim.mask", clamp="int != 0 turns it on; the float is the lerp",
       group_input="Rim Mask", note="needs an exponent texture (its alpha)"),
    # --- diffuse (spec §0, §2.4, §6) ---
    _P("$halflambert", "flag", 0, "§0, §1.1", "half_lambert", scope="plain",
       note="plain VertexLitGeneric path only; the skin path forces half-Lambert"),
    _P("$phongdisablehalflambert", "bool", 0, "§6", "half_lambert", feature="disable_half_lambert"),
    _P("$basemapluminancephongmask", "bool", 0.0, "§6", "luminance_phong_mask", feature="luminance_phong_mask",
       note="mask = lerp(mask, dot(base, (0.3, 0.59, 0.11)), v)"),
    # --- envmap (spec §2.11) ---
    _P("$envmaptint", "vec3", WHITE3, "§1.1, §2.11", "envmap.tint", clamp="raw", scope="vlg",
       group_input="Envmap Tint"),
    _P("$envmapfresnel", "float", 0.0, "§1.1, §2.11", "envmap.fresnel", group_input="Envmap Fresnel"),
    _P("$normalmapalphaenvmapmask", "flag", 0, "§1.1, §2.11", "envmap.normalmap_alpha_mask", scope="vlg"),
    _P("$basealphaenvmapmask", "flag", 0, "§1.1, §2.9", "", scope="vlg",
       note="not used by the skin path; cleared on an opaque base"),
    # --- self-illumination (spec §2.9) ---
    _P("$selfillum", "flag", 0, "§2.9", "selfillum", scope="vlg",
       note="cleared on an opaque base without $selfillumfresnel/$selfillummask"),
    _P("$selfillumtint", "vec3", WHITE3, "§1.1, §2.9", "selfillum.tint", clamp="raw", scope="vlg",
       group_input="Selfillum Tint"),
    _P("$selfillumfresnel", "bool", 0, "§2.9", "selfillum.fresnel", note="counts only with $selfillum"),
    _P("$selfillumfresnelminmaxexp", "vec3", (0.0, 1.0, 1.0), "§1.1, §2.9", "selfillum.fresnel_min_max_exp"),
    # --- albedo (spec §2.8, §2.14) ---
    _P("$color", "vec3", WHITE3, "§2.8, §2.14", "color", clamp="gamma table of $color * $color2", scope="all",
       group_input="Color"),
    _P("$color2", "vec3", WHITE3, "§2.8, §2.14", "color", clamp="gamma table of $color * $color2", scope="all",
       group_input="Color"),
    _P("$blendtintbybasealpha", "bool", 0, "§2.8", "blend_tint_by_base_alpha"),
    _P("$blendtintcoloroverbase", "float", 0.0, "§2.8", "blend_tint_color_over_base",
       group_input="Blend Tint Over Base"),
    # --- opacity (spec §2.12; names and defaults agreed for every shader) ---
    _P("$alpha", "float", 1.0, "§2.8, §2.12", "alpha", clamp="[0, 1]", scope="all", group_input="Alpha"),
    _P("$translucent", "flag", 0, "§2.12", "translucent", scope="all", note="alpha-blended"),
    _P("$alphatest", "flag", 0, "§2.12", "alpha_test", scope="all"),
    _P("$alphatestreference", "float", 0.7, "§2.12", "alpha_test_reference", scope="all",
       note="the cut-off of $alphatest, used only when > 0 (DrawSkin_DX9_Internal); unset or <= 0: the "
            "default shadow state's AlphaFunc(GEQUAL, 0.7) (CShaderShadowDX8::SetDefaultState)"),
    _P("$additive", "flag", 0, "§2.12", "additive", scope="all", note="output added, not alpha-blended"),
    _P("$nocull", "flag", 0, "§4.7", "nocull", scope="all", note="back faces drawn (no VFACE flip)"),
    _P("$vertexalpha", "flag", 0, "§1.1", "vertex_alpha", scope="all",
       note="never read by the skin shader; other shaders multiply by vertex alpha"),
    # --- detail (spec §2.9, §2.14 TextureCombine) ---
    _P("$detailscale", "float", 4.0, "§2.9", "detail.scale", scope="all",
       note="UV scale of the detail texture; default from InitParamsVertexLitGeneric_DX9 (not in the spec tables)"),
    _P("$detailblendmode", "int", 0, "§2.9, §2.14", "detail.blend_mode", scope="all",
       note="TextureCombine mode; 0 = mod2x"),
    _P("$detailblendfactor", "float", 1.0, "§2.9", "detail.blend_factor", scope="all"),
    _P("$detailtint", "vec3", WHITE3, "§2.9", "detail.tint", scope="all", clamp="raw"),
)

_BY_NAME: Mapping[str, ParamSpec] = MappingProxyType({p.name: p for p in PARAMETERS})


def by_name(name: str) -> ParamSpec:
    """The row of ``name`` (lower case, with the "$"); KeyError if the table has none."""
    return _BY_NAME[name]


def default(name: str) -> float | tuple[float, ...]:
    """The runtime default of a numeric parameter (spec §1.0)."""
    value = _BY_NAME[name].default
    if value is None or isinstance(value, str):
        raise KeyError(f"{name} has no numeric runtime default (see its note)")
    return float(value) if isinstance(value, int) else value


def vec3_default(name: str) -> tuple[float, float, float]:
    value = default(name)
    if not isinstance(value, tuple) or len(value) != 3:
        raise KeyError(f"{name} is not a vec3 parameter")
    return (float(value[0]), float(value[1]), float(value[2]))


def float_default(name: str) -> float:
    value = default(name)
    if isinstance(value, tuple):
        raise KeyError(f"{name} is not a scalar parameter")
    return value


def runtime_defaults() -> dict[str, float | tuple[float, ...]]:
    """name -> runtime default of the numeric, non-switch parameters every profile has (what
    ``inspect`` lists as ``default (runtime)`` when the VMT omits them)."""
    return {
        p.name: default(p.name)
        for p in PARAMETERS
        if not p.feature and not p.is_switch and p.type in ("float", "vec3") and p.default is not None
    }


def applies(row: ParamSpec, profile: Profile) -> bool:
    """Whether ``row`` is a parameter of ``profile``'s shader branch."""
    return not row.feature or bool(getattr(profile, row.feature))


def profiles_of(row: ParamSpec) -> tuple[str, ...]:
    return tuple(name for name, prof in PROFILES.items() if applies(row, prof))


def proxy_target(name: str) -> tuple[str, tuple[float, ...]] | None:
    """("vector" | "float", default components) of a shader variable a proxy may write, or None
    when the table has no numeric row for it."""
    row = _BY_NAME.get(name)
    if row is None or row.type in ("texture", "string"):
        return None
    if row.type == "vec3":
        return "vector", vec3_default(name)
    value = row.default if isinstance(row.default, (int, float)) else 0.0
    return "float", (float(value),)


def _cell(value: object) -> str:
    if value is None:
        return "—"
    if isinstance(value, tuple):
        return "[" + " ".join(f"{float(v):g}" for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value).replace("|", "\\|")


def markdown() -> str:
    """``docs/parameters.md``: the table above as Markdown."""
    lines = [
        "# Parameters",
        "",
        "Generated from `source_phong_addon/core/param_table.py` — do not edit by hand; regenerate with",
        "`python -m source_phong_addon.core.param_table --markdown > docs/parameters.md`.",
        "",
        "*Default* is the engine's runtime default (spec §1.0), not the SHADER_PARAM help default.",
        "*Scope*: `all` every shader, `vlg` VertexLitGeneric, `skin` its Phong (skin) path, `plain` its",
        "non-skin path. Switches are read as `int(value) != 0` (spec §1.0).",
        f"At most {MAX_LIGHTS} local lights reach the shader (spec §3, NUM_LIGHTS).",
        "",
        "| parameter | type | default | clamp / reading | scope | profiles | spec | field | group input | note |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in PARAMETERS:
        profiles = ", ".join(profiles_of(p)) if p.feature else "all"
        cells = (f"`{p.name}`", p.type, _cell(p.default), _cell(p.clamp or "—"), p.scope, profiles, p.spec,
                 f"`{p.field}`" if p.field else "—", p.group_input or "—", _cell(p.note or "—"))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    if argv != ["--markdown"]:
        print("usage: python -m source_phong_addon.core.param_table --markdown", file=sys.stderr)
        return 2
    sys.stdout.write(markdown())
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
