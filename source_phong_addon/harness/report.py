"""The accuracy report: error against render time for both modes and both engines.

``source-phong report [--quick] --out DIR`` (commands/report_cmd.py) renders the canonical
scenes for the sample and corpus materials in Source-exact and Blender-lit mode and as the
Principled BSDF setups of other importers (core.lobe_fit anchors), in Cycles and EEVEE, over a
sweep of sample counts, and writes DIR/summary.json (schema: docs/report.md), DIR/report.md,
DIR/report.html (report_html.py: verdicts first) and, with matplotlib, DIR/figures/*.png
(figures.py). Besides the full images it measures the specular lobe alone (k sweep under one
point light), the Blender-lit fit beside the anchors on the same renders, and an extreme suite.

Everything here runs inside one Blender (bpy) process; renders reuse one scene per
(scene, engine) and retarget materials (set_exponent) so EEVEE compiles few shaders.
"""

from __future__ import annotations

import json
import platform
import statistics
import tempfile
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..core.ambient_cube import AmbientCube
from ..core.errors import SourcePhongError
from ..core.lights import Light
from ..core.model import GBuffer, evaluate
from ..core.params import Exponent, SourceMaterial
from ..core.scene import gbuffer_from_channels, read_exr
from ..core.texture import Texture
from .compare import BOUND, interior, metrics, opacity, to_8bit
from .render import RENDER_LAYOUT, add_frame_aovs, frame_material, register_frame_aovs, with_beauty
from .scenes import set_world

SPECULAR_KS = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 100.0, 150.0)  # k in [1, 150]: the exponent range (spec §2.5)
QUICK_KS = (1.0, 4.0, 16.0, 64.0, 150.0)
SPECULAR_BOUNDS = {"bsdf_median": 0.05, "bsdf_worst": 0.10, "osl_worst": 0.02}  # the verdict bounds (docs/report.md)


# --- rendering --------------------------------------------------------------------------------------


# The G-buffer is render.py's (RENDER_LAYOUT, docs/formats.md §3): world position, UV, coverage
# and the interpolated per-vertex frame of the mesh (blender/mesh_frame.py: write_engine_frame), never a node
# group's own shading normal or alpha: the model applies the normal map itself (spec §2.1, §2.2),
# so a wrong normal in any mode shows in its error.


@dataclass
class Shot:
    """One render, decoded: beauty (H, W, 4) linear premultiplied, the G-buffer and the scene
    in engine units (lights, camera position, ambient cube)."""

    beauty: np.ndarray
    gbuffer: GBuffer
    lights: list[Light]
    camera: tuple[float, float, float]
    ambient: AmbientCube
    seconds: float

    @property
    def coverage(self) -> np.ndarray:
        return np.asarray(self.gbuffer.coverage) > 0.5


class Stage:
    """One canonical scene in one engine, reused for many materials and sample counts."""

    def __init__(self, scene_name: str = "sphere", engine: str = "cycles", resolution: int = 64,
                 n_lights: int = 1, osl: bool = False):
        import bpy

        from ..harness.render import configure
        from ..harness.scenes import build_scene

        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.bpy = bpy
        self.scene = bpy.context.scene
        self.canon = build_scene(scene_name, self.scene, n_lights=n_lights)
        self.engine = engine
        self.resolution = resolution
        self.scene_name = scene_name
        register_frame_aovs(bpy.context.view_layer)
        configure(self.scene, engine, 1, resolution)
        if engine == "cycles":
            self.scene.cycles.max_bounces = 0  # direct light only, like the engine
        self.osl = osl  # OSL is switched on per render (use_osl): AOVs need it off
        self._tmp = tempfile.TemporaryDirectory()
        self._blended = False

    def set_world(self, rgb: Sequence[float]) -> None:
        """Uniform world radiance ``rgb``. From 5.0 a world always has a node tree, whose
        Background colour (default 0.05 grey) overrides ``world.color``: set both."""
        set_world(self.scene, rgb)

    def assign(self, mat: Any, material: SourceMaterial | None = None) -> None:
        """Render ``mat`` (which carries render.add_frame_aovs) from now on. ``material``: the
        Source material it draws; where the engine does not draw it opaque, the G-buffer comes
        from a second, opaque render (render.frame_material), since a surface that is not
        opaque writes no AOVs where it is transparent."""
        mesh = self.canon.obj.data
        mesh.materials.clear()
        mesh.materials.append(mat)
        self._blended = material is not None and opacity(material) != "opaque"

    def set_resolution(self, resolution: int) -> None:
        self.scene.render.resolution_x = self.scene.render.resolution_y = resolution
        self.resolution = resolution

    def set_light_energy(self, factor: float) -> None:
        from ..harness.scenes import LIGHTS

        for obj, spec in zip(self.canon.lights, LIGHTS, strict=False):
            obj.data.energy = spec[3] * factor

    def _render_raw(self) -> tuple[dict[str, np.ndarray], float]:
        path = Path(self._tmp.name) / "raw.exr"
        self.scene.render.filepath = str(path)
        t0 = time.perf_counter()
        self.bpy.ops.render.render(write_still=True)
        return read_exr(path), time.perf_counter() - t0

    def frame_channels(self, samples: int = 1) -> dict[str, np.ndarray]:
        """Raw G-buffer channels from an SVM render of render.frame_material (opaque, AOVs only)
        with ``samples``: for materials that write no AOVs of their own (not opaque, or Cycles'
        OSL backend, which writes no shader AOVs). The assigned material is restored."""
        sc = self.scene
        mesh = self.canon.obj.data
        shaded = mesh.materials[0]
        osl = self.engine == "cycles" and sc.cycles.shading_system
        mesh.materials[0] = frame_material()
        if osl:
            sc.cycles.shading_system = False
        self._set_samples(samples)
        try:
            raw, _ = self._render_raw()
        finally:
            if osl:
                sc.cycles.shading_system = True
            mesh.materials[0] = shaded
        return raw

    def _set_samples(self, samples: int) -> None:
        if self.engine == "cycles":
            self.scene.cycles.samples = samples
        else:
            self.scene.eevee.taa_render_samples = samples

    def render(self, samples: int = 1, frame: Mapping[str, np.ndarray] | None = None) -> Shot:
        """Render the assigned material. ``frame``: G-buffer channels to use instead of the
        render's own (:meth:`frame_channels`, e.g. computed once for a sweep under OSL); a
        material assigned as not opaque gets them from a second render (the time reported is
        the shaded render's)."""
        from ..blender.lights import engine_light

        if frame is None and self._blended:
            frame = self.frame_channels(samples)
        self._set_samples(samples)
        raw, seconds = self._render_raw()
        if frame is not None:
            raw = with_beauty(frame, raw)
        gbuffer, beauty = gbuffer_from_channels(raw, RENDER_LAYOUT, f"{self.engine} render")
        cam = tuple(float(v) for v in self.canon.camera.matrix_world.translation)
        lights = [engine_light(o) for o in self.canon.lights]
        return Shot(np.asarray(beauty), gbuffer, lights, cam, self.canon.ambient, seconds)


def model_terms(material: SourceMaterial, textures: Mapping[str, Texture], shot: Shot) -> dict[str, np.ndarray]:
    """The model on the shot's G-buffer (the mesh's per-vertex frame; the model applies the
    normal map itself): {"rgb", "alpha", "normal" (the shading normal it used), and each term}
    (linear, (H, W, 3))."""
    res = evaluate(material, textures, shot.gbuffer, shot.camera, shot.lights, shot.ambient, terms=True)
    out = {"rgb": np.asarray(res.rgb), "alpha": np.asarray(res.alpha), "normal": np.asarray(res.normal)}
    out.update({k: np.asarray(v) for k, v in res.terms.items()})
    return out


def specular_error(rendered: np.ndarray, expected: np.ndarray, mask: np.ndarray) -> dict[str, float]:
    """Specular-only error relative to the engine's specular peak (docs/blender_lit.md): RMSE / peak over
    ``mask``, max / peak, and the energy ratio sum(rendered) / sum(expected)."""
    r = np.asarray(rendered, dtype=np.float64)[..., :3][mask].mean(axis=-1)
    e = np.asarray(expected, dtype=np.float64)[..., :3][mask].mean(axis=-1)
    peak = float(e.max()) if e.size else 0.0
    if peak <= 0.0:
        return {"rel_rmse": float("nan"), "rel_max": float("nan"), "energy_ratio": float("nan"), "peak": peak}
    d = r - e
    return {"rel_rmse": float(np.sqrt((d * d).mean()) / peak), "rel_max": float(np.abs(d).max() / peak),
            "energy_ratio": float(r.sum() / e.sum()) if e.sum() > 0 else float("nan"), "peak": peak}


def finite_report(shot: Shot) -> dict[str, Any]:
    """NaN / Inf / half-float overflow (> 65504) counts in the beauty pass."""
    b = shot.beauty
    return {"nan": int(np.isnan(b).sum()), "inf": int(np.isinf(b).sum()),
            "over_half": int((np.abs(np.nan_to_num(b)) > 65504.0).sum())}


def constant_k(material: SourceMaterial, k: float) -> SourceMaterial:
    """``material`` with a constant $phongexponent k (the lobe sweep)."""
    return replace(material, exponent=Exponent("constant", float(k)))


# --- the specular sweep -----------------------------------------------------------------------------


def specular_sweep(stage: Stage, material: SourceMaterial, textures: Mapping[str, Texture],
                   ks: Sequence[float], configs: Sequence[str], samples: int = 1) -> list[dict[str, Any]]:
    """Specular-only renders of ``material`` for each k and config, against the model's
    specular term. Configs: "bsdf" (fitted Glossy), "multi_ggx", "osl", "sourceio", "plumber".
    One material per config, retargeted per k (no EEVEE recompile)."""
    from ..blender.nodes.blender_lit import (
        build_anchor,
        build_blender_lit,
        enable_osl,
        set_anchor_exponent,
        set_exponent,
    )

    rows = []
    base = constant_k(material, ks[0])
    for config in configs:
        if config in ("sourceio", "plumber"):
            mat = build_anchor(base, textures, config)
        else:
            mat = build_blender_lit(base, textures, engine=stage.engine, lobe="osl" if config == "osl" else "bsdf",
                                    distribution="MULTI_GGX" if config == "multi_ggx" else "GGX",
                                    parts=("specular",))
        add_frame_aovs(mat)
        stage.assign(mat, base)
        frame = None
        if config == "osl":
            frame = stage.frame_channels(samples)  # the camera is fixed over the k sweep
            enable_osl(stage.scene)
        for k in ks:
            if config in ("sourceio", "plumber"):
                set_anchor_exponent(mat, k)
            else:
                set_exponent(mat, k)
            shot = stage.render(samples, frame)
            m = constant_k(material, k)
            expected = model_terms(m, textures, shot)["specular"]
            mask = interior(shot.coverage)
            rendered = shot.beauty[..., :3]
            err = specular_error(rendered, expected, mask)
            # the same error with the best single scale: the lobe's shape alone
            r = rendered[mask].mean(axis=-1).astype(np.float64)
            e = expected[mask].mean(axis=-1)
            s = float((r * e).sum() / (r * r).sum()) if (r * r).sum() > 0 else 0.0
            err["rel_rmse_best_scale"] = float(np.sqrt(((s * r - e) ** 2).mean()) / max(e.max(), 1e-30))
            rows.append({"engine": stage.engine, "config": config, "k": float(k), "samples": samples,
                         "seconds": shot.seconds, **err, **finite_report(shot)})
        if config == "osl":
            stage.scene.cycles.shading_system = False
    return rows


def summarise_sweep(rows: Iterable[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Median and worst rel RMSE per (engine, config)."""
    groups: dict[str, list[float]] = {}
    for r in rows:
        groups.setdefault(f"{r['engine']}/{r['config']}", []).append(r["rel_rmse"])
    return {key: {"median": float(statistics.median(v)), "worst": float(max(v)), "n": len(v)}
            for key, v in groups.items()}


# --- full images: error against render time --------------------------------------------------------


MODES = ("source", "blender")  # this project's two modes
ANCHOR_MODES = ("sourceio", "plumber")  # other importers' Principled BSDF setups (core.lobe_fit.ANCHORS)


def build_mode(stage: Stage, material: SourceMaterial, textures: Mapping[str, Texture], mode: str) -> Any:
    """The material in ``mode``: "source" (Source-exact group), "blender" (Blender-lit) or an
    anchor, "sourceio" / "plumber" (a Principled BSDF with that importer's roughness formula,
    $basetexture as Base Color and $bumpmap as the normal), with render.add_frame_aovs."""
    if mode in ANCHOR_MODES:
        from ..blender.nodes.blender_lit import build_anchor

        mat = build_anchor(material, textures, mode, specular_only=False)
    elif mode == "source":
        from ..blender.nodes import build_material

        mat = build_material(material, textures, lights=stage.canon.lights, ambient=stage.canon.ambient)
    else:
        from ..blender.nodes.blender_lit import build_blender_lit

        mat = build_blender_lit(material, textures, engine=stage.engine)
    add_frame_aovs(mat)
    return mat


def image_errors(shot: Shot, material: SourceMaterial, textures: Mapping[str, Texture]) -> dict[str, Any]:
    """8-bit sRGB max / RMSE / p99 (non-silhouette) and the specular-only relative error
    (the render's excess over the model's non-specular terms, against the model's specular)."""
    terms = model_terms(material, textures, shot)
    alpha = terms["alpha"][..., None]
    expected = np.clip(terms["rgb"], 0.0, 1.0) * alpha
    mask = interior(shot.coverage)
    m = metrics(shot.beauty[..., :3], expected, mask)
    out: dict[str, Any] = {"max": m.max_all, "rmse": float(max(m.rmse)), "p99": float(max(m.p99)),
                           "pixels": m.pixels}
    spec = terms["specular"] * alpha
    if float(spec[mask].max(initial=0.0)) > 0.0:
        rest = (terms["rgb"] - terms["specular"]) * alpha
        out["specular_rel_rmse"] = specular_error(shot.beauty[..., :3] - rest, spec, mask)["rel_rmse"]
    out.update(finite_report(shot))
    out["_images"] = (shot.beauty[..., :3], expected, mask)
    return out


def time_sweep(stage: Stage, material: SourceMaterial, textures: Mapping[str, Texture], mode: str,
               samples: Sequence[int]) -> list[dict[str, Any]]:
    """One row per sample count (image_errors; each keeps ``_images`` for the figures)."""
    stage.assign(build_mode(stage, material, textures, mode), material)
    rows = []
    for n in samples:
        shot = stage.render(n)
        err = image_errors(shot, material, textures)
        rows.append({"material": material.path, "scene": stage.scene_name, "engine": stage.engine, "mode": mode,
                     "samples": n, "seconds": shot.seconds, "resolution": stage.resolution, **err})
    return rows


def at_floor(rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any]:
    """The first row of a sample sweep whose RMSE is at the series' floor (error_floors' rule)."""
    best = min(r["rmse"] for r in rows)
    return next(r for r in rows if r["rmse"] <= best * (1 + FLOOR_TOLERANCE) + 0.01)


# --- extreme cases -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Extreme:
    """One extreme case: material changes on the base lobe material, or a VMT (with textures
    written by :func:`write_extreme_files`) read through the real pipeline; optionally on the
    plane with the camera and / or the point light moved (grazing angles)."""

    label: str
    change: Mapping[str, Any] = field(default_factory=dict)
    vmt: str | None = None  # VMT body, written to materials/extreme/<slug>.vmt
    scene: str = "sphere"
    camera: tuple[float, float, float] | None = None
    lens: float | None = None
    light: tuple[float, float, float] | None = None


# a flat float normal map: the engine runs the skin path only with a $bumpmap (spec §0)
_LOBE_VMT = '"$phong" "1" "$phongfresnelranges" "[1 1 1]" "$phongboost" "1" "$bumpmap" "extreme/normal_flat"'
EXTREMES: tuple[Extreme, ...] = (
    Extreme("k=0.01", {"exponent": Exponent("constant", 0.01)}),
    Extreme("k=0 (texture path)", vmt=f'{_LOBE_VMT} "$phongexponenttexture" "extreme/exponent_255"'
                                      ' "$phongexponentfactor" "-1"'),  # spec §2.5: 1 + (−1)·1 = 0
    Extreme("k=0.5", {"exponent": Exponent("constant", 0.5)}),
    Extreme("$phong without $bumpmap (no skin path)", vmt='"$phong" "1" "$phongexponent" "16"'),
    Extreme("exponent texels 0 / 255", vmt=f'{_LOBE_VMT} "$phongexponenttexture" "extreme/exponent_0_255"'),
    Extreme("k=1", {"exponent": Exponent("constant", 1.0)}),
    Extreme("normal map: zero-length texels", vmt=f'{_LOBE_VMT.replace("normal_flat", "normal_zero")}'
                                                  ' "$phongexponent" "16"'),
    Extreme("k=150", {"exponent": Exponent("constant", 150.0)}),
    Extreme("normal map: back-facing normals", vmt=f'{_LOBE_VMT.replace("normal_flat", "normal_backfacing")}'
                                                   ' "$phongexponent" "4"'),
    Extreme("k=1000", {"exponent": Exponent("constant", 1000.0)}),
    Extreme("grazing view", {"fresnel_ranges": (0.0, 0.5, 1.0)}, scene="plane", camera=(0.0, -3.2, 0.4),
            lens=120.0, light=(0.0, 3.2, 1.5)),
    Extreme("k=1e4", {"exponent": Exponent("constant", 1e4)}),
    Extreme("grazing light", {"exponent": Exponent("constant", 4.0)}, scene="plane", light=(0.0, 3.0, 0.05)),
    Extreme("k=0 (fastpath)", {"exponent": Exponent("fastpath", 0.0), "fastpath": True}),
    Extreme("grazing view and light", {"fresnel_ranges": (0.0, 0.5, 1.0)}, scene="plane",
            camera=(0.0, -3.2, 0.3), lens=120.0, light=(0.0, 3.2, 0.3)),
    Extreme("boost=0", {"boost": 0.0}),
    Extreme("boost=-1", {"boost": -1.0}),
    Extreme("boost=1000", {"boost": 1000.0}),
    Extreme("ranges=[0 0 0]", {"fresnel_ranges": (0.0, 0.0, 0.0)}),
    Extreme("ranges=[1 1 1]", {"fresnel_ranges": (1.0, 1.0, 1.0)}),
    Extreme("ranges=[1 3 8]", {"fresnel_ranges": (1.0, 3.0, 8.0)}),
    Extreme("ranges=[-5 0 100]", {"fresnel_ranges": (-5.0, 0.0, 100.0)}),
)
# the CI subset (tests/harness/test_report.py): every texture case, grazing light, a few values
QUICK_EXTREMES = tuple(e for e in EXTREMES if e.vmt is not None or e.label in
                       ("k=0.01", "k=1e4", "k=0 (fastpath)", "grazing view and light", "boost=1000",
                        "ranges=[-5 0 100]"))
BRIGHT = (1e3, 1e5, 1e7)  # light energy factors for the half-float probe
HALF_MAX = 65504.0

# What the engines cannot do, named in the report where a case goes past the bound (docs/report.md verdicts).
LIMITS: Mapping[str, str] = {
    "bright": "EEVEE's beauty is float16: it saturates at 65504 (never Inf). Source-exact clamps its colour "
              "to 65504 before the Emission, so both engines give the same; Blender-lit BSDFs cannot be "
              "clamped (the light is outside the material)",
    "broad": "Blender-lit: no GGX lobe is broader than roughness 1 (k < 1 and the FASTPATH k = 0 lobe, a "
             "hemisphere about R, use the k = 1 fit)",
    "fresnel": "Blender-lit: a negative Fresnel factor makes a negative BSDF colour, and ×100 at grazing "
               "angles multiplies the lobe's shape error where GGX and Phong differ most",
    "backfacing": "Blender-lit: Cycles' closures bend shading normals that face away from the viewer "
                  "(valid-reflection adjustment) where the engine uses them as is; both engines' BSDFs give "
                  "no light from below the geometric surface",
    "diffuse": "Blender-lit: Lambert instead of half-Lambert (docs/blender_lit.md)",
    "grazing": "Blender-lit: at grazing angles GGX's lobe (about H, stretched) and Phong's (round about R) "
               "differ most, and Lambert vs half-Lambert is largest where N·L is near 0",
    "narrow": "Blender-lit: above k = 250 the roughness follows the k^-1/4 asymptote (floored at 0.01); "
              "the highlight is narrower than a pixel, so the error relative to the peak is not meaningful",
}


def write_extreme_files(root: Path) -> Path:
    """The extreme suite's textures and VMTs under ``root``/materials/extreme (real VTFs, read
    back through core.resolve and core.textures like any material); returns the VMT folder."""
    from sourcepp import vtfpp

    fmt = vtfpp.ImageFormat
    folder = root / "materials" / "extreme"
    folder.mkdir(parents=True, exist_ok=True)

    def vtf(name: str, texels: np.ndarray, out: Any) -> None:
        opts = vtfpp.VTF.CreationOptions()
        opts.output_format = out
        opts.compute_mips = opts.compute_thumbnail = opts.compute_reflectivity = False
        opts.compute_transparency_flags = False
        h, w = texels.shape[:2]
        src = fmt.RGBA32323232F if texels.dtype == np.float32 else fmt.RGBA8888
        data = vtfpp.VTF.create(np.ascontiguousarray(texels).tobytes(), src, w, h, opts).bake()
        (folder / f"{name}.vtf").write_bytes(data)

    cols = np.arange(8)[None, :, None]
    # float texels: (0.5, 0.5, 0.5) decodes to the zero vector (8-bit 128 does not: 2·128/255 − 1 ≠ 0)
    zero = np.where(cols % 4 == 3, np.float32([0.5, 0.5, 1.0, 1.0]), np.float32([0.5, 0.5, 0.5, 1.0]))
    vtf("normal_zero", np.broadcast_to(zero, (8, 8, 4)).astype(np.float32), fmt.RGBA32323232F)
    vtf("normal_flat", np.broadcast_to(np.float32([0.5, 0.5, 1.0, 1.0]), (8, 8, 4)).copy(), fmt.RGBA32323232F)
    # inverted (0, 0, −1), lying in the tangent plane (±1, 0, 0), tilted 80° away (0, 0.98, −0.17)
    facing = np.array([[128, 128, 0, 255], [255, 128, 128, 255], [0, 128, 128, 255], [128, 253, 106, 255]],
                      np.uint8)
    vtf("normal_backfacing", np.broadcast_to(facing[cols[..., 0] % 4], (8, 8, 4)).copy(), fmt.BGRA8888)
    expo = np.where(cols % 4 < 2, np.uint8([0, 0, 0, 255]), np.uint8([255, 0, 0, 255]))  # R = 0 → k 1, 255 → 150
    vtf("exponent_0_255", np.broadcast_to(expo, (8, 8, 4)).copy(), fmt.BGRA8888)
    vtf("exponent_255", np.full((8, 8, 4), 255, np.uint8), fmt.BGRA8888)
    for case in EXTREMES:
        if case.vmt is not None:
            (folder / f"{_file_slug(case.label)}.vmt").write_text(f'"VertexLitGeneric"\n{{\n{case.vmt}\n}}\n')
    return folder


def extreme_materials(base: SourceMaterial, cases: Sequence[Extreme], folder: Path
                      ) -> list[tuple[Extreme, SourceMaterial, dict[str, Texture]]]:
    from ..core.ingest import load

    out = []
    for case in cases:
        if case.vmt is not None:
            m, tex, _ = load(folder / f"{_file_slug(case.label)}.vmt")
        else:
            m, tex = replace(base, **case.change), {}
        out.append((case, m, tex))
    return out


def extreme_verdict(case: str, mode: str, engine: str, row: Mapping[str, Any]) -> str:
    """"exact" (Source-exact within 2/255 of the model), "approximate" (Blender-lit, finite), or
    the engine's limit that the case runs into (LIMITS)."""
    if row.get("nan") or row.get("inf"):
        return "FAIL: non-finite output"
    if case.startswith("light x"):
        if row["beauty_max"] >= HALF_MAX * (1 - 1e-6):
            return "limit: " + LIMITS["bright"]
        return "finite"
    if mode == "source":
        return "exact" if row["max"] <= BOUND else "FAIL: beyond 2/255"
    if case in ("k=0.01", "k=0.5", "k=0 (fastpath)", "k=0 (texture path)"):
        return "limit: " + LIMITS["broad"]
    if case.startswith("ranges=[-5") or case.startswith("ranges=[1 3 8") or case == "boost=-1":
        return "limit: " + LIMITS["fresnel"]
    if "back-facing" in case:
        return "limit: " + LIMITS["backfacing"]
    if case.startswith("grazing"):
        return "limit: " + LIMITS["grazing"]
    if case in ("k=1000", "k=1e4"):
        return "limit: " + LIMITS["narrow"]
    return "approximate: " + LIMITS["diffuse"]


class _Placed:
    """Camera / point light moved for one case, restored afterwards."""

    def __init__(self, stage: Stage, case: Extreme):
        self.stage, self.case = stage, case

    def __enter__(self) -> None:
        from .scenes import _look_at

        canon = self.stage.canon
        self.saved = (tuple(canon.camera.location), canon.camera.data.lens, canon.camera.rotation_euler.copy(),
                      tuple(canon.lights[0].location))
        if self.case.camera is not None:
            canon.camera.location = self.case.camera
            _look_at(canon.camera, (0.0, 0.0, 0.0))
        if self.case.lens is not None:
            canon.camera.data.lens = self.case.lens
        if self.case.light is not None:
            canon.lights[0].location = self.case.light
        self.stage.bpy.context.view_layer.update()

    def __exit__(self, *exc: Any) -> None:
        canon = self.stage.canon
        canon.camera.location, canon.camera.data.lens, canon.camera.rotation_euler, canon.lights[0].location = \
            self.saved
        self.stage.bpy.context.view_layer.update()


def extreme_suite(engine: str, base: SourceMaterial, folder: Path, *, resolution: int = 48,
                  modes: Sequence[str] = ("source", "blender"), cases: Sequence[Extreme] = EXTREMES,
                  bright: Sequence[float] = BRIGHT, sphere: Stage | None = None) -> list[dict[str, Any]]:
    """Each case in each mode, one engine, against the model, under the point light alone (black
    world); then the bright-light probe. ``sphere``: a Stage("sphere", n_lights=1) to reuse (a new
    Stage resets Blender's data, so the plane cases run after the sphere's). Rows keep
    ``_beauty`` (8-bit) for :func:`cross_engine`."""
    rows = []
    todo = extreme_materials(base, cases, folder)
    for scene_name in ("sphere", "plane"):
        here = [t for t in todo if t[0].scene == scene_name]
        if not here and not (scene_name == "sphere" and bright):
            continue
        if scene_name == "sphere" and sphere is not None:
            stage = sphere
        else:
            stage = Stage(scene_name, engine, resolution, n_lights=1)
        stage.set_world((0.0, 0.0, 0.0))
        for case, m, tex in here:
            with _Placed(stage, case):
                for mode in modes:
                    stage.assign(build_mode(stage, m, tex, mode), m)
                    shot = stage.render(1)
                    err = image_errors(shot, m, tex)
                    rendered, _, mask = err.pop("_images")
                    row = {"case": case.label, "scene": case.scene, "engine": stage.engine, "mode": mode, **err,
                           "normal_length_min": _normal_length_min(shot, m, tex)}
                    row["verdict"] = extreme_verdict(case.label, mode, stage.engine, row)
                    row["_beauty"] = (to_8bit(rendered), mask)
                    rows.append(row)
        if scene_name != "sphere":
            continue
        for factor in bright:
            stage.set_light_energy(factor)
            for mode in modes:
                stage.assign(build_mode(stage, base, {}, mode), base)
                shot = stage.render(1)
                row = {"case": f"light x{factor:g}", "scene": "sphere", "engine": stage.engine, "mode": mode,
                       **finite_report(shot),
                       "beauty_max": float(np.nanmax(np.where(np.isfinite(shot.beauty), shot.beauty, 0.0)))}
                row["verdict"] = extreme_verdict(row["case"], mode, stage.engine, row)
                rows.append(row)
        stage.set_light_energy(1.0)
    return rows


def _normal_length_min(shot: Shot, material: SourceMaterial, textures: Mapping[str, Texture]) -> float:
    """Shortest shading normal the model derives from the shot's per-vertex frame and the normal
    map, on covered pixels: 0 would mean a normal without direction (the groups' own normals are
    judged by their error against it)."""
    n = np.linalg.norm(model_terms(material, textures, shot)["normal"], axis=-1)[shot.coverage]
    return float(n.min()) if n.size else float("nan")


def cross_engine(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """EEVEE against Cycles, per case and mode (8-bit levels on pixels interior in both); pops
    the rows' ``_beauty``."""
    by: dict[tuple[str, str], dict[str, tuple[np.ndarray, np.ndarray]]] = {}
    for r in rows:
        if "_beauty" in r:
            by.setdefault((r["case"], r["mode"]), {})[r["engine"]] = r.pop("_beauty")
    out = []
    for (case, mode), shots in by.items():
        if "cycles" in shots and "eevee" in shots:
            (a, ma), (b, mb) = shots["cycles"], shots["eevee"]
            mask = ma & mb
            d = np.abs(a - b).max(axis=-1)[mask]
            out.append({"case": case, "mode": mode, "max": float(d.max(initial=0.0)),
                        "rmse": float(np.sqrt((d * d).mean())) if d.size else 0.0, "pixels": int(mask.sum())})
    return out


# --- error floors -------------------------------------------------------------------------------------

FLOOR_TOLERANCE = 0.10  # "at its floor": within 10% of the lowest error measured (plus 0.01 level)


def mean_series(rows: Iterable[Mapping[str, Any]]) -> dict[str, list[dict[str, float]]]:
    """Per "engine/mode": the mean RMSE, max and seconds over materials at each sample count."""
    acc: dict[str, dict[int, list[Mapping[str, Any]]]] = {}
    for r in rows:
        if "rmse" in r:
            acc.setdefault(f"{r['engine']}/{r['mode']}", {}).setdefault(int(r["samples"]), []).append(r)
    return {key: [{"samples": n, "rmse": statistics.fmean(x["rmse"] for x in rs),
                   "p99": statistics.fmean(x["p99"] for x in rs), "max": statistics.fmean(x["max"] for x in rs),
                   "worst_max": max(x["max"] for x in rs),
                   "seconds": statistics.fmean(x["seconds"] for x in rs), "n": len(rs)}
                  for n, rs in sorted(by.items())] for key, by in acc.items()}


def error_floors(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per engine/mode (material "all": the mean over materials) and per material: the lowest
    RMSE measured and the first sample count (and its render time) within FLOOR_TOLERANCE of it."""
    out = []

    def floor(points: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        first = at_floor(points)
        return {"floor_rmse": min(p["rmse"] for p in points), "samples": first["samples"],
                "seconds": first["seconds"], "rmse": first["rmse"], "p99": first["p99"],
                "max_samples": points[-1]["samples"]}

    for key, points in mean_series(rows).items():
        engine, mode = key.split("/")
        out.append({"engine": engine, "mode": mode, "material": "all", "materials": points[0]["n"], **floor(points)})
    by: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        if "rmse" in r:
            by.setdefault((r["engine"], r["mode"], r["material"]), []).append(r)
    for (engine, mode, material), points in by.items():
        out.append({"engine": engine, "mode": mode, "material": material,
                    **floor(sorted(points, key=lambda p: p["samples"]))})
    return out


# --- the report --------------------------------------------------------------------------------------


FIGURE_RESOLUTION = 256  # the full report's per-material figures are rendered at least this large


def verdicts(summary: Mapping[str, Any]) -> list[dict[str, Any]]:
    """For each engine and mode (the mean over materials): the error floor, the sample count and
    render time that reach it, and whether the mode meets its bound: Source-exact within 2/255 on
    every pixel of every material at 1 sample (pixel-centre rays: more samples average the
    G-buffer the model reads, and the shading of an averaged normal is not the average of the
    shadings, docs/blender_lit.md); Blender-lit the lobe bounds (SPECULAR_BOUNDS, fitted GGX); the
    anchors are held to Blender-lit's lobe bound, for comparison (they claim none)."""
    b = summary["bounds"]
    lobe = summary["specular_summary"]
    out = []
    for f in summary["floors"]:
        if f["material"] != "all":
            continue
        engine, mode = f["engine"], f["mode"]
        images = [r for r in summary["images"] if r["engine"] == engine and r["mode"] == mode]
        failed = sum("error" in r for r in images)
        if mode == "source":
            one = [r["max"] for r in images if "max" in r and r["samples"] == 1]
            more = [r["max"] for r in images if "max" in r and r["samples"] > 1]
            worst = max(one, default=float("inf"))
            bound = f"max ≤ {BOUND:g}/255 on every pixel and material at 1 sample"
            measured = f"worst max {worst:.3g} levels at 1 sample" + (
                f", {max(more):.3g} at more (averaged G-buffer)" if more else "")
            meets = worst <= BOUND
        else:
            stats = lobe.get(f"{engine}/{'bsdf' if mode == 'blender' else mode}")
            bound = (f"lobe RMSE / peak: median ≤ {100 * b['bsdf_median']:g}%, worst ≤ {100 * b['bsdf_worst']:g}%"
                     + (" (Blender-lit's bound)" if mode in ANCHOR_MODES else ""))
            if stats is None:
                measured, meets = "lobe not measured", False
            else:
                measured = f"lobe median {100 * stats['median']:.2f}%, worst {100 * stats['worst']:.2f}%"
                meets = stats["median"] <= b["bsdf_median"] and stats["worst"] <= b["bsdf_worst"]
        out.append({"engine": engine, "mode": mode, "floor_rmse": f["floor_rmse"], "p99": f["p99"],
                    "samples": f["samples"], "seconds": f["seconds"], "max_samples": f["max_samples"],
                    "materials": f["materials"], "failed": failed, "bound": bound, "measured": measured,
                    "meets": bool(meets and not failed)})
    return out


def run_report(out: Path, materials: Sequence[tuple[SourceMaterial, dict[str, Texture]]], *, quick: bool = True,
               resolution: int = 48, engines: Sequence[str] = ("cycles", "eevee"), draw: bool | None = None,
               figure_resolution: int | None = None) -> dict[str, Any]:
    """Render everything, write out/summary.json, out/report.md, out/report.html and (with
    matplotlib; ``draw`` None: when it imports) out/figures/*.png; return the summary. The
    per-material figures show the render at the series' floor, re-rendered at
    ``figure_resolution`` (default: ``resolution`` when quick, else at least FIGURE_RESOLUTION)."""
    import bpy

    from . import figures
    from .report_html import html_page

    draw = figures.available() if draw is None else draw
    fig_res = figure_resolution or (resolution if quick else max(resolution, FIGURE_RESOLUTION))
    out.mkdir(parents=True, exist_ok=True)
    figs = out / "figures"
    if draw:
        figs.mkdir(exist_ok=True)
    ks = QUICK_KS if quick else SPECULAR_KS
    # EEVEE at 64 samples costs ~40 s a render on 2 CPU cores and is past its floor (1 sample), so
    # the full sweep stops at 32 there (the whole report stays under ~10 minutes)
    full_counts = {"cycles": (1, 2, 4, 8, 16, 32, 64), "eevee": (1, 2, 4, 8, 16, 32)}
    # the anchors are references, not tuned here: every other count of the full sweep is enough
    # to show where they converge, and keeps the report's time (EEVEE most) near what it was
    anchor_counts = {"cycles": (1, 4, 16, 64), "eevee": (1, 4, 16)}
    lobe = SourceMaterial(path="lobe (F = 1, mask 1)", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                          exponent=Exponent("constant", 16.0), fresnel_ranges=(1.0, 1.0, 1.0))
    summary: dict[str, Any] = {"format": "source-phong-report/2", "quick": quick, "resolution": resolution,
                               "blender": bpy.app.version_string, "platform": platform.platform(),
                               "bounds": SPECULAR_BOUNDS, "specular": [], "images": [], "extremes": [],
                               "figures": [], "figures_note": None if draw else
                               f"figures not drawn: matplotlib is not installed; {figures.INSTALL_HINT}"}
    folder = write_extreme_files(out / "extreme")
    for engine in engines:
        configs = ("bsdf", "sourceio", "plumber") + (("osl", "multi_ggx") if engine == "cycles" else ())
        stage = Stage("sphere", engine, resolution, n_lights=1, osl=engine == "cycles")
        stage.set_world((0.0, 0.0, 0.0))
        summary["specular"] += specular_sweep(stage, lobe, {}, ks, configs)
        summary["extremes"] += extreme_suite(engine, lobe, folder, resolution=resolution, sphere=stage,
                                             cases=QUICK_EXTREMES if quick else EXTREMES)
        stage = Stage("sphere", engine, resolution, n_lights=3)
        stage.set_world(tuple(sum(c[i] for c in stage.canon.ambient.colors) / 6.0 for i in range(3)))
        for material, textures in materials:
            for mode in MODES + ANCHOR_MODES:
                try:
                    counts = (1, 4, 16) if quick else (anchor_counts if mode in ANCHOR_MODES else full_counts)[engine]
                    rows = time_sweep(stage, material, textures, mode, counts)
                except (SourcePhongError, OSError) as exc:  # one bad material is listed, the report goes on
                    summary["images"].append({"material": material.path, "engine": engine, "mode": mode,
                                              "error": f"{type(exc).__name__}: {exc}"})
                    continue
                if draw:
                    summary["figures"].append(_material_figure(stage, material, textures, mode, rows, fig_res, figs))
                for r in rows:
                    r.pop("_images")
                summary["images"] += rows
    summary["specular_summary"] = summarise_sweep(summary["specular"])
    summary["error_vs_time"] = mean_series(summary["images"])
    summary["floors"] = error_floors([r for r in summary["images"] if "rmse" in r])
    summary["verdicts"] = verdicts(summary)
    summary["extremes_cross_engine"] = cross_engine(summary["extremes"])
    for r in summary["extremes"]:
        r.pop("_beauty", None)
    summary["plot"] = {"file": "figures/error_vs_time.png", "series": list(summary["error_vs_time"]),
                       "points": "mean over materials per sample count"}
    if draw:
        plots = (("error_vs_time", figures.error_vs_time(summary["error_vs_time"]),
                  "Full images: RMSE and p99 against render time"),
                 ("specular_vs_exponent", figures.specular_vs_exponent(summary["specular"], SPECULAR_BOUNDS),
                  "Specular lobe error against exponent"))
        summary["figures"][:0] = [{"file": f"figures/{kind}.png", "kind": kind, "title": title,
                                   **figures.save(fig, figs / f"{kind}.png")} for kind, fig, title in plots]
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=float))
    (out / "report.md").write_text(markdown(summary))
    (out / "report.html").write_text(html_page(summary, out), encoding="utf-8")
    return summary


def _material_figure(stage: Stage, material: SourceMaterial, textures: Mapping[str, Texture], mode: str,
                     rows: list[dict[str, Any]], resolution: int, figs: Path) -> dict[str, Any]:
    """render | model | signed difference at the series' floor (the floor row itself, or that
    sample count re-rendered at ``resolution``); marks the floor row with its ``figure``."""
    from . import figures

    row = at_floor(rows)
    shown: Mapping[str, Any] = row
    if resolution != stage.resolution:
        low = stage.resolution
        stage.set_resolution(resolution)
        shot = stage.render(row["samples"])
        stage.set_resolution(low)
        shown = {"samples": row["samples"], "seconds": shot.seconds, "resolution": resolution,
                 **image_errors(shot, material, textures)}
    name = f"{_slug(material.path)}_{stage.engine}_{mode}.png"
    title = figures.triptych_title(material.path, stage.engine, mode, shown)
    size = figures.save(figures.triptych(shown["_images"], title), figs / name)
    row["figure"] = f"figures/{name}"
    return {"file": row["figure"], "kind": "material", "title": title.replace("\n", "; "),
            "material": material.path, "engine": stage.engine, "mode": mode,
            **{k: shown[k] for k in ("samples", "seconds", "resolution", "max", "rmse", "p99")}, **size}


def _file_slug(label: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in label).strip("_")[:60]


def _slug(path: str) -> str:
    stem = path.replace("\\", "/").rsplit("/", 1)[-1]
    return "".join(c if c.isalnum() else "_" for c in stem)[:60]


def markdown(s: Mapping[str, Any]) -> str:
    from .figures import series_label

    lines = [f"# Source Phong accuracy report (Blender {s['blender']}, {s['resolution']} px,"
             f" {'quick' if s['quick'] else 'full'})", "",
             "## Verdicts (mean over materials; floor: the first sample count within"
             f" {100 * FLOOR_TOLERANCE:.0f}% + 0.01 level of the lowest RMSE)", "",
             "| engine · mode | floor RMSE | p99 there | samples | seconds | bound | measured | meets |",
             "|---|---|---|---|---|---|---|---|"]
    for v in s.get("verdicts", []):
        lines.append(f"| {series_label(v['engine'], v['mode'])} | {v['floor_rmse']:.3g} | {v['p99']:.3g} |"
                     f" {v['samples']} of {v['max_samples']} | {v['seconds']:.3g} | {v['bound']} | {v['measured']} |"
                     f" {'yes' if v['meets'] else 'NO'} |")
    lines += ["", "Figures and the extreme suite's verdict grid: report.html."
              if s.get("figures") else (s.get("figures_note") or ""), ""]
    lines += ["## Specular lobe under one point light (RMSE / engine specular peak)", "",
             "| engine/config | median | worst | n |", "|---|---|---|---|"]
    for key, v in s["specular_summary"].items():
        lines.append(f"| {key} | {100 * v['median']:.2f}% | {100 * v['worst']:.2f}% | {v['n']} |")
    lines += ["", "Per exponent:", "", "| engine | config | k | rel RMSE | best-scale rel RMSE | energy ratio | s |",
              "|---|---|---|---|---|---|---|"]
    for r in s["specular"]:
        lines.append(f"| {r['engine']} | {r['config']} | {r['k']:g} | {100 * r['rel_rmse']:.2f}% |"
                     f" {100 * r['rel_rmse_best_scale']:.2f}% | {r['energy_ratio']:.3f} | {r['seconds']:.3f} |")
    lines += ["", "## Full images: error (8-bit sRGB levels) against render time", ""]
    lines += [f"![{f['title']}]({f['file']})" for f in s.get("figures", []) if f["kind"] != "material"] + [""]
    lines += ["### Error floor: the first sample count within "
              f"{100 * FLOOR_TOLERANCE:.0f}% (+0.01 level) of the lowest RMSE measured", "",
              "| engine | mode | material | floor RMSE | reached at samples | seconds | of max samples |",
              "|---|---|---|---|---|---|---|"]
    for f in s.get("floors", []):
        name = f"all ({f['materials']}, mean)" if f["material"] == "all" else f["material"]
        lines.append(f"| {f['engine']} | {f['mode']} | {name} | {f['floor_rmse']:.2f} | {f['samples']} |"
                     f" {f['seconds']:.3f} | {f['max_samples']} |")
    lines += ["", "| material | engine | mode | samples | s | max | RMSE | p99 | specular rel RMSE | figure |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in s["images"]:
        if "error" in r:
            lines.append(f"| {r['material']} | {r['engine']} | {r['mode']} | FAILED: {r['error']} |||||||")
            continue
        fig = f"![]({r['figure']})" if "figure" in r else ""
        sr = r.get("specular_rel_rmse")
        lines.append(f"| {r['material']} | {r['engine']} | {r['mode']} | {r['samples']} | {r['seconds']:.3f} |"
                     f" {r['max']:.2f} | {r['rmse']:.2f} | {r['p99']:.2f} | "
                     f"{'' if sr is None else f'{100 * sr:.1f}%'} | {fig} |")
    lines += ["", "## Extreme cases (NaN / Inf / |value| > 65504 in the beauty pass; 8-bit error vs model)", "",
              "Source-exact must stay within 2/255 of the model; Blender-lit is approximate by design, and the"
              " verdict names the engine's limit where one applies.", "",
              "| case | engine | mode | NaN | Inf | >half | max | RMSE | specular rel RMSE | verdict |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in s["extremes"]:
        sr = r.get("specular_rel_rmse")
        value = f"{r['max']:.3g}" if "max" in r else f"beauty max {r.get('beauty_max', float('nan')):.6g}"
        lines.append(f"| {r['case']} | {r['engine']} | {r['mode']} | {r['nan']} | {r['inf']} | {r['over_half']} |"
                     f" {value} | {r.get('rmse', float('nan')):.3g} | {'' if sr is None else f'{100 * sr:.3g}%'} |"
                     f" {r.get('verdict', '')} |")
    if s.get("extremes_cross_engine"):
        lines += ["", "EEVEE against Cycles, same case and mode (8-bit levels, pixels interior in both):", "",
                  "| case | mode | max | RMSE | pixels |", "|---|---|---|---|---|"]
        for r in s["extremes_cross_engine"]:
            lines.append(f"| {r['case']} | {r['mode']} | {r['max']:.3g} | {r['rmse']:.3g} | {r['pixels']} |")
    return "\n".join(lines) + "\n"
