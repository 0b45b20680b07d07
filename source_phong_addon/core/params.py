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
        comes from the exponent texture's red channel per texel). spec §2.5: FASTPATH max(c, 0);
        a constant $phongexponent; without an exponent texture the white stand-in gives
        1 + factor (MP $phongexponentfactor) or 150."""
        e = self.exponent
        if self.fastpath or e.source in ("fastpath", "constant"):
            return e.value
        if self.has("exponent"):
            return None
        return 1.0 + e.factor if e.source == "factor" else 150.0

    @property
    def samples_exponent_texture(self) -> bool:
        """The exponent texture is read (spec §1.2, §2.5, §2.6, §2.10): not in FASTPATH, and for
        k (texture or factor exponent), the albedo tint (its G) or the rim mask (its A)."""
        if self.fastpath or not self.has("exponent"):
            return False
        return self.constant_exponent() is None or self.tint is None or self.rim.mask != 0.0

    @property
    def mask_source(self) -> str:
        """Where the Phong mask comes from (spec §2.2)."""
        if self.fastpath or self.basemap_alpha_phong_mask:
            return "base_alpha"
        return "bump_alpha" if self.has("bump") else "flat_bump_alpha"
