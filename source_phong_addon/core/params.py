"""The resolved, immutable material: what the engine's skin shader will actually use.

``SourceMaterial`` is the one value that flows from ingestion to the model, the node compiler
and ``inspect``. Every field holds the *engine-effective* value (spec §1, §7 "constants resolved
on the CPU"), never a raw VMT string. Resolution itself lives in ``core/resolve.py``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal, overload

from .param_table import FRESNEL_RANGES_DEFAULT, float_default, vec3_default

Vec3 = tuple[float, float, float]


def vec3(values: Iterable[float]) -> Vec3:
    """Three floats as a Vec3 (a ValueError when there are not exactly three)."""
    x, y, z = (float(v) for v in values)
    return (x, y, z)

ColourSpace = Literal["sRGB", "raw"]
# spec §2.14: base is sRGB; bump, exponent, warps and masks are raw data.
TextureRole = Literal[
    "base", "bump", "exponent", "lightwarp", "phongwarp", "envmap", "selfillummask", "detail"
]
ROLE_COLOUR_SPACE: Mapping[str, ColourSpace] = MappingProxyType(
    {
        "base": "sRGB",
        "bump": "raw",
        "exponent": "raw",
        "lightwarp": "raw",
        "phongwarp": "raw",
        "envmap": "sRGB",
        "selfillummask": "raw",
        "detail": "sRGB",
    }
)


@dataclass(frozen=True)
class Param:
    """One effective VMT parameter after evaluation, with where its value came from."""

    value: float | tuple[float, ...] | str
    source: str  # e.g. "materials/x.vmt:12" or "materials/x.vmt:12 (>=dx90 block)" or "default"


@dataclass(frozen=True)
class TextureSlot:
    """A texture the shader binds: engine path (normalised: lower case, '/', no '.vtf')."""

    role: TextureRole
    path: str
    colour_space: ColourSpace


@dataclass(frozen=True)
class Exponent:
    """spec §2.5: how the Phong exponent k is chosen."""

    source: Literal["constant", "texture", "factor", "fastpath"]
    value: float  # constant: $phongexponent (>0); fastpath: max(c, 0); texture: 150 (no texture) or nan
    factor: float = 0.0  # $phongexponentfactor (MP only); 0 = off


# spec §2.5 with §1.2: the one rule for the Phong exponent k. SourceMaterial calls it with the
# resolved values, core/model_constants with the same values made finite (NaN and inf replaced).
@overload
def uniform_exponent(source: str, value: float, factor: float, fastpath: bool, texture: Literal[False]) -> float: ...
@overload
def uniform_exponent(source: str, value: float, factor: float, fastpath: bool, texture: bool) -> float | None: ...
def uniform_exponent(source: str, value: float, factor: float, fastpath: bool, texture: bool) -> float | None:
    """k when one value serves every texel, else None: k is then 1 + 149·R (or 1 + factor·R with
    the MP $phongexponentfactor) of the exponent texture's red channel. ``texture``: k may come
    from an exponent texture; without one the white stand-in (R = 1) gives 1 + factor or 150.
    FASTPATH (spec §1.2): k = max(c11.w, 0), c11.w = $phongexponent if > 0, else the factor if
    set, else -1 (so 0)."""
    if fastpath:
        if source in ("fastpath", "constant"):
            return max(value, 0.0)
        return max(factor, 0.0) if source == "factor" else 0.0
    if source == "constant" or (source == "fastpath" and value > 0.0):
        return value
    if texture:
        return None
    return 1.0 + factor if source == "factor" and factor != 0.0 else 150.0


def reads_exponent_texture(k: float | None, fastpath: bool, texture: bool, albedo_tint: bool, rim_mask: bool) -> bool:
    """The shader reads the exponent texture (spec §1.2, §2.5, §2.6, §2.10): never in FASTPATH;
    otherwise, when one is bound, for k (``k`` None), the albedo tint (its G) or the rim mask (its A)."""
    return not fastpath and texture and (k is None or albedo_tint or rim_mask)


@dataclass(frozen=True)
class Rim:
    """spec §2.10: rim light constants (all default when rim is off)."""

    enabled: bool = False
    exponent: float = float_default("$rimlightexponent")  # max($rimlightexponent, 1)
    boost: float = float_default("$rimlightboost")  # scales only the ambient-cube part
    mask: float = 0.0  # rimMaskCtl: lerp factor toward exponent-texture alpha; 0 = off


@dataclass(frozen=True)
class EnvMap:
    """spec §2.11 (skin path): envmap constants."""

    tint: Vec3 = vec3_default("$envmaptint")
    fresnel: float = float_default("$envmapfresnel")
    normalmap_alpha_mask: bool = False  # $normalmapalphaenvmapmask
    scale: float = 1.0  # ENV_MAP_SCALE of the profile (spec §2.12)


@dataclass(frozen=True)
class SelfIllum:
    """spec §2.9."""

    tint: Vec3 = vec3_default("$selfillumtint")
    fresnel: bool = False
    fresnel_min_max_exp: Vec3 = vec3_default("$selfillumfresnelminmaxexp")


@dataclass(frozen=True)
class Detail:
    """spec §2.9, §2.14: the detail texture (role "detail") and how TextureCombine blends it."""

    scale: float = float_default("$detailscale")  # UV scale relative to the base texture
    blend_mode: int = 0  # $detailblendmode (TextureCombine mode; 0 = mod2x)
    blend_factor: float = float_default("$detailblendfactor")
    tint: Vec3 = vec3_default("$detailtint")


@dataclass(frozen=True)
class ProxySpec:
    """One entry of the material's ``Proxies`` block, as data (run by ``core/proxies.py``).

    ``params``: (lower-case key, raw value) in file order, first occurrence of each key.
    """

    name: str
    params: tuple[tuple[str, str], ...]
    line: int

    @overload
    def get(self, key: str) -> str | None: ...
    @overload
    def get(self, key: str, default: str) -> str: ...
    def get(self, key: str, default: str | None = None) -> str | None:
        for k, v in self.params:
            if k == key:
                return v
        return default


@dataclass(frozen=True)
class SourceMaterial:
    """Engine-effective parameters of one material for one profile (spec §7 constants)."""

    path: str  # the VMT it came from (as given)
    shader: str  # lower case, e.g. "vertexlitgeneric"
    profile: str  # e.g. "sdk2013-mp"
    phong: bool  # the skin (Phong) path runs: $phong and the WantsSkinShader gate (spec §0)
    fastpath: bool = False  # FASTPATH_NOBUMP (spec §1.2)
    exponent: Exponent = Exponent("texture", 150.0)
    boost: float = float_default("$phongboost")
    fresnel_ranges: Vec3 = FRESNEL_RANGES_DEFAULT
    tint: Vec3 | None = vec3_default("$phongtint")  # None: albedo tint lerp(1, base, e.g) (spec §2.6)
    basemap_alpha_phong_mask: bool = False  # bamask: mask = base alpha, normal flat
    invert_phong_mask: bool = False  # inverts only the envmap mask (spec §5)
    # spec §0: the skin path (phong True) forces half-Lambert (the rd profile may turn it off,
    # §6); the plain VertexLitGeneric path uses $halflambert (default off: Lambert)
    half_lambert: bool = True
    luminance_phong_mask: float = 0.0  # later branches only (spec §6); 0 in SDK 2013
    rim: Rim = Rim()
    envmap: EnvMap | None = None  # None: no CUBEMAP combo
    selfillum: SelfIllum | None = None  # None: no SELFILLUM combo
    blend_tint_by_base_alpha: bool = False
    blend_tint_color_over_base: float = 0.0
    color: Vec3 = (1.0, 1.0, 1.0)  # M.rgb = gamma table of $color * $color2 (linear)
    alpha: float = float_default("$alpha")  # M.a = clamp($alpha, 0, 1)
    # opacity (spec §2.12): none of translucent / alpha_test / additive set means OPAQUE (alpha 1)
    alpha_test: bool = False
    translucent: bool = False
    additive: bool = False  # $additive: output added to the framebuffer, not alpha-blended
    alpha_test_reference: float = float_default("$alphatestreference")
    nocull: bool = False  # $nocull: back faces drawn; otherwise culled
    vertex_alpha: bool = False  # $vertexalpha (never read by the skin shader, spec §1.1)
    detail: Detail | None = None  # None: no DETAILTEXTURE combo
    textures: Mapping[str, TextureSlot] = field(default_factory=lambda: MappingProxyType({}))
    params: Mapping[str, Param] = field(default_factory=lambda: MappingProxyType({}))
    warnings: tuple[str, ...] = ()
    unsupported: tuple[str, ...] = ()
    proxies: tuple[ProxySpec, ...] = ()  # the Proxies block in order (blocks only)

    def has(self, role: str) -> bool:
        return role in self.textures

    def constant_exponent(self) -> float | None:
        """The Phong exponent k when it is one value for the whole material, else None (it then
        comes from the exponent texture's red channel per texel): :func:`uniform_exponent`."""
        e = self.exponent
        return uniform_exponent(e.source, e.value, e.factor, self.fastpath, self.has("exponent"))

    def stand_in_exponent(self) -> float:
        """k with the white stand-in (R = 1) in place of any exponent texture: the value of a
        Phong Exponent input that a texture, when bound, overrides."""
        e = self.exponent
        return uniform_exponent(e.source, e.value, e.factor, self.fastpath, False)

    @property
    def samples_exponent_texture(self) -> bool:
        """The exponent texture is read: :func:`reads_exponent_texture` (a negative $phongtint red
        selects the albedo tint, spec §2.6)."""
        albedo_tint = self.tint is None or self.tint[0] < 0.0
        return reads_exponent_texture(self.constant_exponent(), self.fastpath, self.has("exponent"), albedo_tint,
                                      self.rim.mask != 0.0)

    @property
    def mask_source(self) -> str:
        """Where the Phong mask comes from (spec §2.2)."""
        if self.fastpath or self.basemap_alpha_phong_mask:
            return "base_alpha"
        return "bump_alpha" if self.has("bump") else "flat_bump_alpha"
