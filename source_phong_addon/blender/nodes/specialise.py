"""Which "static combo" a material + scene needs: the structural features of its node group.

Like the engine's shader combos (spec §1.2, §2), the features decide which nodes exist; the
parameter *values* (boost, ranges, tint, exponent, rim ...) are group inputs, so materials that
differ only in values share one node-group datablock.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Literal

from ...core.params import SourceMaterial
from ...core.texture import Texture
from .detail import mode as detail_mode

LightKind = Literal["point", "spot", "sun"]
MAX_LIGHTS = 4  # spec §3: NUM_LIGHTS 0..4 on ps_2_b


@dataclass(frozen=True)
class Specialisation:
    lights: tuple[str, ...] = ()  # one slot per light that feeds the group, by kind
    base: bool = False  # a base texture feeds "Base Color"/"Base Alpha" (else white, spec §7 step 1)
    mask: Literal["one", "input"] = "one"  # Phong mask: 1 (flat stand-in) or the "Phong Mask" input
    exponent: Literal["constant", "texture", "factor"] = "constant"  # spec §2.5 (fastpath -> constant)
    exponent_map: bool = False  # the exponent texture feeds the group (k, albedo tint or rim mask)
    fresnel: Literal["ranges", "constant"] = "ranges"  # x = y = z folds F to one value (spec §2.3)
    tint: Literal["none", "constant", "albedo"] = "constant"  # spec §2.6
    rim: bool = False
    rim_mask: bool = False
    lightwarp: str = ""  # image name of the light warp ("" = none)
    phongwarp: str = ""
    # (clamp s, clamp t) of each warp: the VTF's CLAMPS/CLAMPT flags address it (spec §4 item 6), as the model
    lightwarp_clamp: tuple[bool, bool] = (False, False)
    phongwarp_clamp: tuple[bool, bool] = (False, False)
    envmap: str = ""
    # spec §2.9: "" (no SELFILLUM combo), "alpha" (mask = base alpha), "mask" ($selfillummask
    # texture, per RGB channel) or "fresnel" ($selfillumfresnel: vertex-normal Fresnel x base alpha)
    selfillum: Literal["", "alpha", "mask", "fresnel"] = ""
    blend_tint: bool = False
    half_lambert: bool = True  # spec §2.4 (skin path) / §0 plain path, §6 $phongdisablehalflambert
    luminance_mask: bool = False  # spec §6: mask = lerp(mask, luminance(base), ctrl) (later branches)
    bamask_alpha: bool = False  # alpha = M.a (spec §2.12: bamask, selfillum or blendtint)
    alpha: bool = False  # the material emits alpha (mix with Transparent)
    detail: int = -1  # DETAIL_BLEND_MODE of $detail (nodes/detail.py), -1: no DETAILTEXTURE combo
    uber: bool = False

    @property
    def name(self) -> str:
        """'Source Phong <features> <hash>', stable across sessions (Blender names <= 63 chars)."""
        fields = asdict(self)
        if self.detail < 0:  # no detail: the names (and saved files' groups) of before $detail existed
            del fields["detail"]
        digest = hashlib.sha1(repr(sorted(fields.items())).encode()).hexdigest()[:6]
        if self.uber:
            return f"Source Phong uber L{len(self.lights)} {digest}"
        parts = ["L" + "".join(k[:2] for k in self.lights) if self.lights else "L0"]
        parts.append({"constant": "kc", "texture": "ktex", "factor": "kfac"}[self.exponent])
        if self.fresnel == "constant":
            parts.append("Fc")
        for flag, label in (
            (self.rim, "rim"),
            (self.lightwarp, "lw"),
            (self.phongwarp, "pw"),
            (self.envmap, "env"),
            (self.selfillum, "si"),
            (not self.half_lambert, "lam"),
            (self.luminance_mask, "lum"),
            (self.alpha, "a"),
            (self.detail >= 0, f"d{self.detail}"),
        ):
            if flag:
                parts.append(label)
        return f"Source Phong {' '.join(parts)} {digest}"[:63]


def specialise(
    material: SourceMaterial,
    lights: Sequence[str] = ("point",),
    images: Mapping[str, str] | None = None,
    uber: bool = False,
    roles: frozenset[str] | set[str] | None = None,
    clamps: Mapping[str, tuple[bool, bool]] | None = None,
) -> Specialisation:
    """The features ``material`` needs with ``lights`` (kinds, in slot order).

    ``images`` maps texture role -> Blender image name, for the roles sampled inside the group
    (light warp, phong warp, envmap), so that a different warp texture is a different group.
    ``roles``: the texture roles actually decoded (default: every slot of the material); a
    slot without a texture is the engine's stand-in, i.e. a constant (spec §1.1).
    ``clamps``: role -> the (CLAMPS, CLAMPT) flags of the warp textures (default: wrap both).
    """
    _check_lights(lights)
    images = dict(images or {})
    clamps = dict(clamps or {})
    m = material

    def has(role: str) -> bool:
        return m.has(role) and (roles is None or role in roles)

    fast = m.fastpath
    if fast or m.exponent.source in ("constant", "fastpath"):
        exponent = "constant"
    elif m.exponent.source == "factor" or m.exponent.factor != 0.0:
        exponent = "factor"
    else:
        exponent = "texture"
    has_exp = has("exponent") and not fast
    if exponent != "constant" and not has_exp:
        exponent = "constant"  # white stand-in: k = 1 + 149 (or 1 + factor), one value (spec §2.5)
    tint = "none" if fast else ("albedo" if m.tint is None else "constant")
    if tint == "constant" and tuple(m.tint) == (1.0, 1.0, 1.0) and not uber:
        tint = "none"
    x, y, z = m.fresnel_ranges
    fresnel = "constant" if (x == y == z and not uber) else "ranges"
    rim = m.rim.enabled and not fast and m.phong  # spec §0: no skin path, no rim
    rim_mask = rim and m.rim.mask != 0.0 and has_exp
    mask_source = m.mask_source
    selfillum = _selfillum(m, has("selfillummask"))
    mask_input = (mask_source == "base_alpha" and has("base")) or (mask_source == "bump_alpha" and has("bump"))
    if uber:
        return _uber(m, lights, exponent, tint, images, clamps, selfillum, has("detail"))
    return Specialisation(
        lights=tuple(lights),
        base=has("base"),
        mask="input" if mask_input else "one",
        exponent=exponent,
        exponent_map=has_exp and (exponent != "constant" or tint == "albedo" or rim_mask),
        fresnel=fresnel,
        tint=tint,
        rim=rim,
        rim_mask=rim_mask,
        lightwarp=images.get("lightwarp", "") if has("lightwarp") else "",
        phongwarp=images.get("phongwarp", "") if has("phongwarp") else "",
        lightwarp_clamp=clamps.get("lightwarp", (False, False)) if has("lightwarp") else (False, False),
        phongwarp_clamp=clamps.get("phongwarp", (False, False)) if has("phongwarp") else (False, False),
        envmap=images.get("envmap", "") if (m.envmap is not None and has("envmap")) else "",
        selfillum=selfillum,
        blend_tint=m.blend_tint_by_base_alpha and m.selfillum is None,  # $selfillum wins
        half_lambert=bool(m.half_lambert),
        luminance_mask=m.luminance_phong_mask != 0.0,
        bamask_alpha=m.basemap_alpha_phong_mask,
        alpha=uses_alpha(m),
        detail=detail_mode(m, has("detail")),
    )


def _uber(m: SourceMaterial, lights: Sequence[str], exponent: Literal["constant", "texture", "factor"],
          tint: Literal["none", "constant", "albedo"], images: Mapping[str, str],
          clamps: Mapping[str, tuple[bool, bool]], selfillum: Literal["", "alpha", "mask", "fresnel"],
          has_detail: bool) -> Specialisation:
    """The full group (for comparison): every input, the material's combos where they are structural."""
    return Specialisation(
        lights=tuple(lights),
        base=True,
        mask="input",
        exponent="texture" if exponent == "texture" else exponent,
        exponent_map=True,
        fresnel="ranges",
        tint="albedo" if tint == "albedo" else "constant",
        rim=True,
        rim_mask=True,
        lightwarp=images.get("lightwarp", ""),
        phongwarp=images.get("phongwarp", ""),
        lightwarp_clamp=clamps.get("lightwarp", (False, False)),
        phongwarp_clamp=clamps.get("phongwarp", (False, False)),
        envmap=images.get("envmap", "") if m.envmap is not None else "",
        selfillum=selfillum,
        blend_tint=m.blend_tint_by_base_alpha and m.selfillum is None,  # $selfillum wins
        half_lambert=bool(m.half_lambert),
        luminance_mask=True,  # ctrl 0 gives the mask unchanged
        bamask_alpha=m.basemap_alpha_phong_mask,
        alpha=uses_alpha(m),
        detail=detail_mode(m, has_detail),
        uber=True,
    )


def _check_lights(lights: Sequence[str]) -> None:
    if len(lights) > MAX_LIGHTS:
        raise ValueError(f"at most {MAX_LIGHTS} local lights feed the skin shader (spec §3)")
    for kind in lights:
        if kind not in ("point", "spot", "sun"):
            raise ValueError(f"light kind {kind!r}: expected point, spot or sun")


def _selfillum(m: SourceMaterial, has_mask: bool) -> Literal["", "alpha", "mask", "fresnel"]:
    """spec §2.9: which self-illumination variant runs (``m.selfillum`` is None when the resolver
    cleared $selfillum on an opaque base texture)."""
    if m.selfillum is None:
        return ""
    if m.selfillum.fresnel:
        return "fresnel"
    return "mask" if has_mask else "alpha"


VTF_ALPHA_FLAGS = 0x1000 | 0x2000  # ONEBITALPHA | EIGHTBITALPHA (SDK 2013 public/vtf/vtf.h)
DEFAULT_ALPHA_REF = 0.7  # CShaderShadowDX8::SetDefaultState: AlphaFunc(GEQUAL, 0.7)


def texture_is_translucent(tex: Texture | None) -> bool:
    """ITexture::IsTranslucent: the VTF has ONEBITALPHA or EIGHTBITALPHA; an image that is no VTF
    counts as translucent when a texel's alpha is below 1; a stand-in never (as core.model)."""
    if tex is None or tex.stand_in:
        return False
    if tex.source_file.lower().endswith(".vtf"):
        return bool(tex.flags & VTF_ALPHA_FLAGS)
    return bool((tex.pixels[..., 3] < 1.0).any())


def alpha_blends(m: SourceMaterial, base: Texture | None) -> bool:
    """The framebuffer blends with the shader's alpha (BaseShader.cpp SetNormalBlendingShadowState /
    SetAdditiveBlendingShadowState, the rule core.model follows): only with a base texture, then
    $alpha < 1 or $vertexalpha, or $translucent on a translucent base without $selfillum or
    $alphatest. Otherwise the pixel is written opaque (alpha 1) whatever the shader's alpha."""
    if not m.has("base"):
        return False
    if m.alpha < 1.0 or getattr(m, "vertex_alpha", False):
        return True
    if m.selfillum is not None or m.alpha_test or not m.translucent:
        return False
    return texture_is_translucent(base)


def alpha_test_reference(m: SourceMaterial) -> float:
    """$alphatestreference when > 0 (DrawSkin_DX9_Internal sets AlphaFunc(GEQUAL, ref) only then),
    else the default shadow state's 0.7."""
    ref = float(getattr(m, "alpha_test_reference", 0.0))
    return ref if ref > 0.0 else DEFAULT_ALPHA_REF


def uses_alpha(m: SourceMaterial) -> bool:
    """The group outputs the shader's alpha (spec §2.12) because blending or the alpha test may
    read it; otherwise the material is opaque (alpha 1)."""
    return bool(m.translucent or m.alpha_test or m.alpha < 1.0 or getattr(m, "vertex_alpha", False)
                or getattr(m, "additive", False))
