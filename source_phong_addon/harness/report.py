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
from .compare import interior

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


def set_world(scene: Any, rgb: Sequence[float]) -> None:
    world = scene.world
    world.color = tuple(float(c) for c in rgb[:3])
    tree = world.node_tree
    if tree is not None:
        for node in tree.nodes:
            if node.bl_idname == "ShaderNodeBackground":
                node.inputs["Color"].default_value = (*world.color, 1.0)
                node.inputs["Strength"].default_value = 1.0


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
