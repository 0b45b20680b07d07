"""UnlitGeneric: the SDK 2013 pixel shader ``vertexlit_and_unlit_generic_ps2x.fxc`` with its
diffuse lighting off, in numpy. Not in the spec (which covers the lit skin path); each step cites
the shader source. No lights and no ambient cube: the colour is the base texture itself.

    base   = tex2D(base) (sRGB-decoded per texel, spec §2.14 / Q5); white without one
    base   = TextureCombine(base, detail.rgb * $detailtint, mode, f)        (core/detail.py)
    albedo = base.rgb * M.rgb, or the $blendtintbybasealpha lerp (as spec §2.8)
    alpha  = M.a * base.a (M.a alone with $selfillum or $blendtintbybasealpha)
    Dc     = TextureCombinePostLighting(albedo, detail, mode, f)             (modes 5, 6)
    Dc     = lerp(Dc, $selfillumtint * albedo, mask)   mask = $selfillummask.rgb or base.a
    env    = ENV_MAP_SCALE * cube(R) * $envmaptint, then lerp(env, env^2, $envmapcontrast)
             and lerp(grey(env), env, $envmapsaturation); R = 2 N (N·E) - E (N·N), N the
             interpolated vertex normal, E = eye - P (CalcReflectionVectorUnnormalized)
    rgb    = Dc + env

Left out, with a warning where a material asks for them: $envmapmask and $basealphaenvmapmask
(no such fields yet), $vertexcolor / the vertex alpha (the G-buffer carries no vertex colour: 1),
$selfillumfresnel (the ps2x shader has no such combo), seamless and distance-alpha combos.
Opacity follows the same engine blend state as the lit model (core/model_constants.py).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from .detail import UNLIT_DETAIL_MODES, DetailConstants, detail_combine, detail_post_lighting, detail_uv
from .gbuffer import GBuffer, ModelResult, covered_pixels, flatten
from .model_constants import _finite, _finite3, alpha_blends, alpha_test_reference
from .params import SourceMaterial
from .sampler import EnvCube, Sampler, envmap_from_textures, finite_texture, prepare_cube, sample_cube_texels
from .texture import Texture
from .vectors import Vec, dot, normalize

TERMS = ("diffuse", "specular", "rim", "envmap", "selfillum")
GREY = (0.299, 0.587, 0.114)  # the shader's greyscale weights for $envmapsaturation


def _lookup(tex: Mapping[str, Texture], role: str, uv: np.ndarray, channels: int = 4) -> np.ndarray | None:
    t = tex.get(role)
    if t is None:
        return None
    return np.array(Sampler(t, channels=channels)(uv[:, 0], uv[:, 1]), dtype=np.float64)  # a writable copy


def _detail(material: SourceMaterial, tex: dict[str, Texture],
            w: list[str]) -> tuple[DetailConstants, np.ndarray] | None:
    d = getattr(material, "detail", None)
    if d is None or "detail" not in tex:
        return None
    if int(d.blend_mode) not in UNLIT_DETAIL_MODES:
        w.append(f"{material.path}: $detailblendmode {int(d.blend_mode)} is not one of 0..9; the detail is ignored")
        return None
    # spec §2.14 (skin helper; the generic helper does the same): raw for mod2x, sRGB otherwise
    tex["detail"] = replace(tex["detail"], colour_space="raw" if int(d.blend_mode) == 0 else "sRGB")
    constants = DetailConstants(scale=_finite(d.scale, 4.0, "$detailscale", w), blend_mode=int(d.blend_mode),
                                blend_factor=_finite(d.blend_factor, 1.0, "$detailblendfactor", w))
    tint = _finite3(getattr(d, "tint", (1.0, 1.0, 1.0)), (1.0, 1.0, 1.0), "$detailtint", w)
    return constants, tint


def _envmap(material: SourceMaterial, cube: EnvCube, normal: Vec, to_eye: Vec, w: list[str]) -> np.ndarray:
    """ENV_MAP_SCALE * texCUBE(R) * $envmaptint, contrast, saturation; (3, n)."""
    e = material.envmap
    assert e is not None
    n_dot_e = dot(normal, to_eye)
    n_dot_n = dot(normal, normal)
    r = [2.0 * normal[i] * n_dot_e - to_eye[i] * n_dot_n for i in range(3)]
    env = np.asarray(sample_cube_texels(cube, r[0], r[1], r[2]), dtype=np.float64)
    env = env * _finite(e.scale, 1.0, "ENV_MAP_SCALE", w)
    env *= _finite3(e.tint, (1.0, 1.0, 1.0), "$envmaptint", w)[:, None]
    contrast = _finite(getattr(e, "contrast", 0.0), 0.0, "$envmapcontrast", w)
    env = env + (env * env - env) * contrast
    saturation = _finite3(tuple(np.broadcast_to(getattr(e, "saturation", 1.0), (3,))), (1.0, 1.0, 1.0),
                          "$envmapsaturation", w)
    grey = GREY[0] * env[0] + GREY[1] * env[1] + GREY[2] * env[2]
    return grey + (env - grey) * saturation[:, None]


def _colour(material: SourceMaterial, tex: dict[str, Texture], uv: np.ndarray, detail, w: list[str]):
    """Base (+ detail), albedo, lit diffuse (+ post-lighting detail, self-illumination), alpha."""
    n = uv.shape[0]
    base = _lookup(tex, "base", uv)
    base = np.ones((4, n)) if base is None else base
    detail_texels = None
    if detail is not None:
        constants, tint = detail
        detail_texels = _lookup(tex, "detail", detail_uv(uv, constants.scale))
        assert detail_texels is not None
        detail_texels[:3] *= tint[:, None]  # detailColor.rgb *= g_DetailTint
        base = detail_combine(constants, base, detail_texels)
    m = _finite3(material.color, (1.0, 1.0, 1.0), "$color", w)[:, None]
    rgb, a = base[:3], base[3]
    if material.blend_tint_by_base_alpha and material.selfillum is None:
        over = _finite(material.blend_tint_color_over_base, 0.0, "$blendtintcoloroverbase", w)
        albedo = rgb + ((rgb * m + (m - rgb * m) * over) - rgb) * a
    else:
        albedo = rgb * m
    lit = albedo
    if detail is not None and detail_texels is not None:
        lit = detail_post_lighting(detail[0], lit, detail_texels)
    if material.selfillum is not None:
        mask = _lookup(tex, "selfillummask", uv, channels=3)
        tint = _finite3(material.selfillum.tint, (1.0, 1.0, 1.0), "$selfillumtint", w)[:, None]
        lit = lit + (tint * albedo - lit) * (a if mask is None else mask)
    return base, albedo, lit


def _alpha(material: SourceMaterial, tex: Mapping[str, Texture], base_alpha: np.ndarray, w: list[str]) -> np.ndarray:
    """alpha = M.a * base.a (M.a with self-illumination or blend tint), then the blend state."""
    ma = min(max(_finite(material.alpha, 1.0, "$alpha", w), 0.0), 1.0)
    shader = np.full(base_alpha.shape, ma) if (material.selfillum is not None or material.blend_tint_by_base_alpha) \
        else ma * base_alpha
    alpha = shader if alpha_blends(material, tex.get("base"), ma) else np.ones(base_alpha.shape)
    if material.alpha_test:
        ref = alpha_test_reference(material, w)
        alpha = np.where(shader >= ref, alpha, 0.0)
    return alpha


def evaluate(material: SourceMaterial, textures: Mapping[str, Texture], gbuffer: GBuffer,
             camera_position: Sequence[float], envmap: EnvCube | None = None, terms: bool = False) -> ModelResult:
    """Shade every covered G-buffer pixel as UnlitGeneric (module docstring); linear RGB."""
    w: list[str] = []
    eye = np.asarray(camera_position, dtype=np.float64)
    if eye.shape != (3,) or not np.isfinite(eye).all():
        raise ValueError(f"camera position: expected 3 finite numbers, got {camera_position!r}")
    tex = {r: finite_texture(t) for r, t in textures.items() if t is not None and r in material.textures}
    for key in ("$envmapmask", "$basealphaenvmapmask"):
        if key in material.params:
            w.append(f"{material.path}: {key} is not modelled for UnlitGeneric; the envmap is unmasked")
    detail = _detail(material, tex, w)
    shape = gbuffer.shape
    flat = flatten(gbuffer)
    count = flat["position"].shape[0]
    covered = covered_pixels(gbuffer, flat, w)
    index = np.nonzero(covered)[0]
    uv = flat["uv"][index]
    base, albedo, lit = _colour(material, tex, uv, detail, w)
    env = np.zeros_like(lit)
    cube = envmap if envmap is not None else (envmap_from_textures(tex) if material.envmap is not None else None)
    if material.envmap is not None and cube is None:
        w.append(f"{material.path}: no envmap cube given; the envmap term is 0")
    normals = flat.get("vertex_normal", flat.get("normal"))
    assert normals is not None  # GBuffer requires one of them
    (nx, ny, nz), _ = normalize(tuple(normals[index].T.copy()))
    if material.envmap is not None and cube is not None:
        p = flat["position"][index]
        to_eye = (eye[0] - p[:, 0], eye[1] - p[:, 1], eye[2] - p[:, 2])
        env = _envmap(material, cube if callable(cube) else prepare_cube(cube),
                      (nx, ny, nz), to_eye, w)
    out_rgb = np.zeros((count, 3))
    out_rgb[index] = (lit + env).T
    out_alpha = np.zeros(count)
    out_alpha[index] = _alpha(material, tex, base[3], w)
    term_arrays = None
    if terms:
        parts = {"diffuse": albedo, "selfillum": lit - albedo, "envmap": env,
                 "specular": np.zeros_like(lit), "rim": np.zeros_like(lit)}
        term_arrays = {}
        for name in TERMS:
            full = np.zeros((count, 3))
            full[index] = parts[name].T
            term_arrays[name] = full.reshape(shape + (3,))
    normal = np.zeros((count, 3))
    normal[index] = np.stack([nx, ny, nz], axis=-1)  # the interpolated vertex normal, normalised
    return ModelResult(rgb=out_rgb.reshape(shape + (3,)), alpha=out_alpha.reshape(shape), terms=term_arrays,
                       normal=normal.reshape(shape + (3,)), coverage=covered.reshape(shape), warnings=tuple(w),
                       additive=bool(getattr(material, "additive", False)))
