"""The accuracy report: error against render time for both modes and both engines.

``source-phong report [--quick] --out DIR`` (commands/report_cmd.py) renders the canonical
scenes for the sample and corpus materials in Source-exact and Blender-lit mode, in Cycles and
EEVEE, over a sweep of sample counts, and writes DIR/report.md, PNG figures and
DIR/summary.json (schema: docs/report.md). Besides the full images it measures the specular
lobe alone (k sweep under one point light), the Blender-lit fit beside the Principled BSDF
setups of other importers (core.lobe_fit anchors) on the same renders, and an extreme suite.

Everything here runs inside one Blender (bpy) process; renders reuse one scene per
(scene, engine) and retarget materials (set_exponent) so EEVEE compiles few shaders.
"""

from __future__ import annotations

import json
import math
import platform
import statistics
import tempfile
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..core.ambient_cube import AmbientCube
from ..core.lights import Light
from ..core.model import GBuffer, evaluate
from ..core.params import Exponent, SourceMaterial
from ..core.scene import ChannelSpec, gbuffer_from_channels, read_exr
from ..core.texture import Texture
from .compare import interior, metrics, to_8bit
from .scenes import set_world

SPECULAR_KS = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 100.0, 150.0)  # k in [1, 150] (issue 6 tests)
QUICK_KS = (1.0, 4.0, 16.0, 64.0, 150.0)
SPECULAR_BOUNDS = {"bsdf_median": 0.05, "bsdf_worst": 0.10, "osl_worst": 0.02}  # issue 6


# --- rendering --------------------------------------------------------------------------------------


# where each G-buffer layer lives in Blender's render (material.add_gbuffer_aovs; docs/formats.md)
_VL = "ViewLayer"
LAYOUT: Mapping[str, ChannelSpec] = {
    "beauty": ChannelSpec.plain(f"{_VL}.Combined", "RGBA"),
    "position": ChannelSpec.pair(f"{_VL}.sp_pos_hi", f"{_VL}.sp_pos_lo", "RGB"),
    "normal": ChannelSpec.pair(f"{_VL}.sp_nrm_hi", f"{_VL}.sp_nrm_lo", "RGB"),
    "uv": ChannelSpec.pair(f"{_VL}.sp_uv_hi", f"{_VL}.sp_uv_lo", "RG"),
    "coverage": ChannelSpec.plain(f"{_VL}.sp_uv_hi", "B"),
}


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

        from ..blender.nodes import GBUFFER_AOVS
        from ..harness.render import configure
        from ..harness.scenes import build_scene

        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.bpy = bpy
        self.scene = bpy.context.scene
        self.canon = build_scene(scene_name, self.scene, n_lights=n_lights)
        self.engine = engine
        self.resolution = resolution
        self.scene_name = scene_name
        layer = bpy.context.view_layer
        for name in GBUFFER_AOVS:
            aov = layer.aovs.add()
            aov.name = name
            aov.type = "COLOR"
        configure(self.scene, engine, 1, resolution)
        if engine == "cycles":
            self.scene.cycles.max_bounces = 0  # direct light only, like the engine
        self.osl = osl  # OSL is switched on per render (use_osl): AOVs need it off
        self._tmp = tempfile.TemporaryDirectory()

    def set_world(self, rgb: Sequence[float]) -> None:
        """Uniform world radiance ``rgb``. From 5.0 a world always has a node tree, whose
        Background colour (default 0.05 grey) overrides ``world.color``: set both."""
        set_world(self.scene, rgb)

    def assign(self, mat: Any) -> None:
        mesh = self.canon.obj.data
        mesh.materials.clear()
        mesh.materials.append(mat)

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

    def gbuffer_of(self, twin: Any) -> dict[str, np.ndarray]:
        """Raw G-buffer channels from an SVM render of ``twin`` (a material with the same texture,
        normal and AOV nodes, without script nodes). Cycles' OSL backend writes no shader AOVs,
        so OSL renders take their G-buffer from such a twin (see specular_sweep)."""
        sc = self.scene
        osl = self.engine == "cycles" and sc.cycles.shading_system
        self.assign(twin)
        if self.engine == "cycles":
            sc.cycles.shading_system = False
        raw, _ = self._render_raw()
        if osl:
            sc.cycles.shading_system = True
        return raw

    def render(self, samples: int = 1, gbuffer: Mapping[str, np.ndarray] | None = None) -> Shot:
        """Render the assigned material. Cycles' OSL backend writes no shader AOVs, so with OSL
        on the G-buffer comes from a second render of the same material without OSL (same
        geometry and normal nodes; the time reported is the OSL render's)."""
        from ..blender.lights import engine_light

        sc = self.scene
        if self.engine == "cycles":
            sc.cycles.samples = samples
        else:
            sc.eevee.taa_render_samples = samples
        raw, seconds = self._render_raw()
        if gbuffer is not None:
            raw = {**gbuffer, **{k: v for k, v in raw.items() if ".Combined." in k}}
        gbuffer, beauty = gbuffer_from_channels(raw, LAYOUT, f"{self.engine} render")
        cam = tuple(float(v) for v in self.canon.camera.matrix_world.translation)
        lights = [engine_light(o) for o in self.canon.lights]
        return Shot(np.asarray(beauty), gbuffer, lights, cam, self.canon.ambient, seconds)


def model_terms(material: SourceMaterial, textures: Mapping[str, Texture], shot: Shot) -> dict[str, np.ndarray]:
    """The model on the shot's G-buffer: {"rgb", "alpha", and each term} (linear, (H, W, 3))."""
    g = shot.gbuffer
    nrm = np.asarray(g.normal)
    length = np.linalg.norm(nrm, axis=-1, keepdims=True)
    gbuffer = replace(g, normal=np.where(length > 0, nrm / np.maximum(length, 1e-30), 0.0))
    res = evaluate(material, textures, gbuffer, shot.camera, shot.lights, shot.ambient, terms=True)
    out = {"rgb": np.asarray(res.rgb), "alpha": np.asarray(res.alpha)}
    out.update({k: np.asarray(v) for k, v in res.terms.items()})
    return out


def specular_error(rendered: np.ndarray, expected: np.ndarray, mask: np.ndarray) -> dict[str, float]:
    """Specular-only error relative to the engine's specular peak (issue 6): RMSE / peak over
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
            mat = build_anchor(base, textures, config, gbuffer=True)
        else:
            mat = build_blender_lit(base, textures, engine=stage.engine, lobe="osl" if config == "osl" else "bsdf",
                                    distribution="MULTI_GGX" if config == "multi_ggx" else "GGX",
                                    parts=("specular",), gbuffer=True)
        gbuffer = None
        if config == "osl":
            gbuffer = stage.gbuffer_of(build_blender_lit(base, textures, parts=("specular",), gbuffer=True))
            enable_osl(stage.scene)
        stage.assign(mat)
        for k in ks:
            if config in ("sourceio", "plumber"):
                set_anchor_exponent(mat, k)
            else:
                set_exponent(mat, k)
            shot = stage.render(samples, gbuffer)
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


def build_mode(stage: Stage, material: SourceMaterial, textures: Mapping[str, Texture], mode: str) -> Any:
    """The material in ``mode``: "source" (Source-exact group) or "blender" (Blender-lit)."""
    if mode == "source":
        from ..blender.nodes import build_material

        return build_material(material, textures, lights=stage.canon.lights, ambient=stage.canon.ambient,
                              gbuffer=True)
    from ..blender.nodes.blender_lit import build_blender_lit

    return build_blender_lit(material, textures, engine=stage.engine, gbuffer=True)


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
    mat = build_mode(stage, material, textures, mode)
    stage.assign(mat)
    rows = []
    for n in samples:
        shot = stage.render(n)
        err = image_errors(shot, material, textures)
        rows.append({"material": material.path, "scene": stage.scene_name, "engine": stage.engine, "mode": mode,
                     "samples": n, "seconds": shot.seconds, **err})
    return rows


# --- extreme cases -----------------------------------------------------------------------------------

EXTREMES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("k=0.01", {"exponent": Exponent("constant", 0.01)}),
    ("k=0.5", {"exponent": Exponent("constant", 0.5)}),
    ("k=1", {"exponent": Exponent("constant", 1.0)}),
    ("k=150", {"exponent": Exponent("constant", 150.0)}),
    ("k=1000", {"exponent": Exponent("constant", 1000.0)}),
    ("k=1e4", {"exponent": Exponent("constant", 1e4)}),
    ("k=0 (fastpath)", {"exponent": Exponent("fastpath", 0.0), "fastpath": True}),
    ("boost=0", {"boost": 0.0}),
    ("boost=-1", {"boost": -1.0}),
    ("boost=1000", {"boost": 1000.0}),
    ("ranges=[0 0 0]", {"fresnel_ranges": (0.0, 0.0, 0.0)}),
    ("ranges=[1 1 1]", {"fresnel_ranges": (1.0, 1.0, 1.0)}),
    ("ranges=[1 3 8]", {"fresnel_ranges": (1.0, 3.0, 8.0)}),
    ("ranges=[-5 0 100]", {"fresnel_ranges": (-5.0, 0.0, 100.0)}),
)
BRIGHT = (1e3, 1e5, 1e7)  # light energy factors for the half-float probe


def extreme_suite(stage: Stage, base: SourceMaterial, modes: Sequence[str] = ("source", "blender"),
                  cases: Sequence[tuple[str, dict[str, Any]]] = EXTREMES) -> list[dict[str, Any]]:
    rows = []
    for label, change in cases:
        m = replace(base, **change)
        for mode in modes:
            stage.assign(build_mode(stage, m, {}, mode))
            shot = stage.render(1)
            err = image_errors(shot, m, {})
            err.pop("_images")
            rows.append({"case": label, "engine": stage.engine, "mode": mode, **err})
    for factor in BRIGHT:
        stage.set_light_energy(factor)
        for mode in modes:
            stage.assign(build_mode(stage, base, {}, mode))
            shot = stage.render(1)
            rows.append({"case": f"light x{factor:g}", "engine": stage.engine, "mode": mode, **finite_report(shot),
                         "beauty_max": float(np.nanmax(np.where(np.isfinite(shot.beauty), shot.beauty, 0.0)))})
    stage.set_light_energy(1.0)
    return rows


# --- figures -----------------------------------------------------------------------------------------


def heat(diff: np.ndarray, scale: float = 8.0) -> np.ndarray:
    """|difference| in 8-bit levels -> RGB heat map (black 0, red at scale/2, yellow-white at scale)."""
    t = np.clip(diff / scale, 0.0, 1.0)
    return np.stack([np.clip(2 * t, 0, 1), np.clip(2 * t - 0.5, 0, 1), np.clip(2 * t - 1, 0, 1)], axis=-1)


def write_png(path: Path, rgb: np.ndarray) -> None:
    from ..core.oiio import openimageio

    oiio = openimageio()
    px = np.ascontiguousarray(np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    h, w, c = px.shape
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(w, h, c, "uint8"))
    out.write_image(px)
    out.close()


def triptych(images: tuple[np.ndarray, np.ndarray, np.ndarray], path: Path) -> None:
    """render | model | difference heat map (8-bit sRGB levels, 8 levels = white)."""
    rendered, expected, mask = images
    a, b = to_8bit(rendered), to_8bit(expected)
    diff = np.abs(a - b).max(axis=-1) * mask
    strip = np.concatenate([a / 255.0, b / 255.0, heat(diff)], axis=1)
    write_png(path, strip)


def loglog_plot(series: Mapping[str, Sequence[tuple[float, float]]], path: Path, size: int = 320) -> None:
    """A log-log scatter/line plot (x = seconds, y = RMSE) drawn with numpy; one colour per series."""
    palette = [(0.9, 0.2, 0.2), (0.2, 0.6, 0.9), (0.2, 0.8, 0.3), (0.9, 0.7, 0.1), (0.7, 0.3, 0.9), (0.5, 0.5, 0.5)]
    img = np.ones((size, size, 3))
    pts = [(x, y) for s in series.values() for x, y in s if x > 0 and y > 0]
    if not pts:
        write_png(path, img)
        return
    xs, ys = np.log10([p[0] for p in pts]), np.log10([p[1] for p in pts])
    x0, x1 = xs.min() - 0.1, xs.max() + 0.1
    y0, y1 = ys.min() - 0.1, ys.max() + 0.1
    pad = 20
    img[pad:size - pad, pad] = 0.0
    img[size - pad, pad:size - pad] = 0.0
    for i, (_, s) in enumerate(series.items()):
        col = palette[i % len(palette)]
        prev = None
        for x, y in s:
            if x <= 0 or y <= 0:
                continue
            px = int(pad + (math.log10(x) - x0) / (x1 - x0) * (size - 2 * pad))
            py = int(size - pad - (math.log10(y) - y0) / (y1 - y0) * (size - 2 * pad))
            img[max(py - 2, 0):py + 3, max(px - 2, 0):px + 3] = col
            if prev is not None:
                for t in np.linspace(0, 1, 50):
                    qx, qy = int(prev[0] + t * (px - prev[0])), int(prev[1] + t * (py - prev[1]))
                    img[qy, qx] = col
            prev = (px, py)
    write_png(path, img)


# --- the report --------------------------------------------------------------------------------------


def run_report(out: Path, materials: Sequence[tuple[SourceMaterial, dict[str, Texture]]], *, quick: bool = True,
               resolution: int = 48, engines: Sequence[str] = ("cycles", "eevee")) -> dict[str, Any]:
    """Render everything, write out/report.md, out/summary.json and figures; return the summary."""
    import bpy

    out.mkdir(parents=True, exist_ok=True)
    figs = out / "figures"
    figs.mkdir(exist_ok=True)
    ks = QUICK_KS if quick else SPECULAR_KS
    sample_counts = (1, 4, 16) if quick else (1, 2, 4, 8, 16, 32, 64)
    lobe = SourceMaterial(path="lobe (F = 1, mask 1)", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                          exponent=Exponent("constant", 16.0), fresnel_ranges=(1.0, 1.0, 1.0))
    summary: dict[str, Any] = {"format": "source-phong-report/1", "quick": quick, "resolution": resolution,
                               "blender": bpy.app.version_string, "platform": platform.platform(),
                               "bounds": SPECULAR_BOUNDS, "specular": [], "images": [], "extremes": []}
    for engine in engines:
        configs = ("bsdf", "sourceio", "plumber") + (("osl", "multi_ggx") if engine == "cycles" else ())
        stage = Stage("sphere", engine, resolution, n_lights=1, osl=engine == "cycles")
        stage.set_world((0.0, 0.0, 0.0))
        summary["specular"] += specular_sweep(stage, lobe, {}, ks, configs)
        summary["extremes"] += extreme_suite(stage, lobe, cases=EXTREMES if not quick else EXTREMES[:: 2])
        stage = Stage("sphere", engine, resolution, n_lights=3)
        stage.set_world(tuple(sum(c[i] for c in stage.canon.ambient.colors) / 6.0 for i in range(3)))
        for material, textures in materials:
            for mode in ("source", "blender"):
                try:
                    rows = time_sweep(stage, material, textures, mode, sample_counts)
                except Exception as exc:  # noqa: BLE001 - one bad material is listed, the report goes on
                    summary["images"].append({"material": material.path, "engine": engine, "mode": mode,
                                              "error": f"{type(exc).__name__}: {exc}"})
                    continue
                name = f"{_slug(material.path)}_{engine}_{mode}.png"
                triptych(rows[0].pop("_images"), figs / name)
                for r in rows[1:]:
                    r.pop("_images")
                rows[0]["figure"] = f"figures/{name}"
                summary["images"] += rows
    summary["specular_summary"] = summarise_sweep(summary["specular"])
    series: dict[str, list[tuple[float, float]]] = {}
    for r in summary["images"]:
        if "rmse" in r:
            series.setdefault(f"{r['engine']}/{r['mode']}", []).append((r["seconds"], max(r["rmse"], 1e-3)))
    for key in series:
        series[key] = _mean_by_time(series[key])
    loglog_plot(series, figs / "error_vs_time.png")
    summary["plot"] = {"file": "figures/error_vs_time.png", "series": list(series)}
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=float))
    (out / "report.md").write_text(markdown(summary))
    return summary


def _mean_by_time(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    return sorted(points)


def _slug(path: str) -> str:
    stem = path.replace("\\", "/").rsplit("/", 1)[-1]
    return "".join(c if c.isalnum() else "_" for c in stem)[:60]


def markdown(s: Mapping[str, Any]) -> str:
    lines = [f"# Source Phong accuracy report (Blender {s['blender']}, {s['resolution']} px,"
             f" {'quick' if s['quick'] else 'full'})", "",
             "## Specular lobe under one point light (RMSE / engine specular peak)", "",
             "| engine/config | median | worst | n |", "|---|---|---|---|"]
    for key, v in s["specular_summary"].items():
        lines.append(f"| {key} | {100 * v['median']:.2f}% | {100 * v['worst']:.2f}% | {v['n']} |")
    lines += ["", "Per exponent:", "", "| engine | config | k | rel RMSE | best-scale rel RMSE | energy ratio | s |",
              "|---|---|---|---|---|---|---|"]
    for r in s["specular"]:
        lines.append(f"| {r['engine']} | {r['config']} | {r['k']:g} | {100 * r['rel_rmse']:.2f}% |"
                     f" {100 * r['rel_rmse_best_scale']:.2f}% | {r['energy_ratio']:.3f} | {r['seconds']:.3f} |")
    lines += ["", "## Full images: error (8-bit sRGB levels) against render time", "",
              "![error vs time](figures/error_vs_time.png)", "",
              "| material | engine | mode | samples | s | max | RMSE | p99 | specular rel RMSE | figure |",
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
    lines += ["", "## Extreme cases (NaN / Inf / |value| > 65504 in the beauty pass; error vs model)", "",
              "| case | engine | mode | NaN | Inf | >half | max | RMSE |", "|---|---|---|---|---|---|---|---|"]
    for r in s["extremes"]:
        lines.append(f"| {r['case']} | {r['engine']} | {r['mode']} | {r['nan']} | {r['inf']} | {r['over_half']} |"
                     f" {r.get('max', float('nan')):.2f} | {r.get('rmse', float('nan')):.2f} |")
    return "\n".join(lines) + "\n"
