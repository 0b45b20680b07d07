"""Headless render of a material on a canonical scene: beauty + G-buffer EXR and OUT.json.

Blender renders with comparison settings (blender_headless.md: pixel-centre samples, Standard
view, no dither, transparent film) into a multi-part EXR; we read it back by channel name
(part order differs between engines), rebuild the hi/lo AOVs to full precision and write ONE
multi-layer float EXR (one part) with the channels of ``LAYERS``, plus ``OUT.json`` describing
the scene (camera, lights in engine units, ambient cube, material, profile, channel names), so
the model can be evaluated on exactly the same samples.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core import lights as core_lights
from ..core.oiio import openimageio
from ..core.params import SourceMaterial
from ..core.texture import Texture
from .scenes import build_scene

# layer -> channel names in the EXR we write ("Layer.Channel")
LAYERS: dict[str, tuple[str, ...]] = {
    "Beauty": ("R", "G", "B", "A"),  # linear, alpha = coverage x material alpha
    "Position": ("X", "Y", "Z"),  # world space
    "Normal": ("X", "Y", "Z"),  # the shading normal the group used (unit, world space)
    "UV": ("U", "V"),  # Blender UV (v up)
    "Coverage": ("A",),  # 1 where the mesh was hit
}
ENGINES = {"cycles": "CYCLES", "eevee": None}


@dataclass
class RenderResult:
    exr: Path
    json: Path
    layers: dict[str, np.ndarray]  # name -> (H, W, C) float32, row 0 at the TOP
    scene: dict[str, Any]
    seconds: dict[str, float] = field(default_factory=dict)


def eevee_id() -> str:
    import bpy

    items = bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items.keys()
    return "BLENDER_EEVEE_NEXT" if "BLENDER_EEVEE_NEXT" in items else "BLENDER_EEVEE"


def configure(scene: Any, engine: str, samples: int, resolution: int) -> None:
    """Comparison settings (blender_headless.md)."""
    scene.render.engine = "CYCLES" if engine == "cycles" else eevee_id()
    scene.render.resolution_x = scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = True
    scene.render.dither_intensity = 0.0
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    if engine == "cycles":
        scene.cycles.device = "CPU"
        scene.cycles.samples = samples
        scene.cycles.use_adaptive_sampling = False
        scene.cycles.use_denoising = False
        scene.cycles.filter_width = 0.01
        scene.cycles.seed = 0
        scene.cycles.max_bounces = 0
        scene.cycles.transparent_max_bounces = 8
    else:
        scene.eevee.taa_render_samples = samples
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):
        settings.media_type = "MULTI_LAYER_IMAGE"  # 5.0
    settings.file_format = "OPEN_EXR_MULTILAYER"
    settings.color_depth = "32"


def render_material(
    material: SourceMaterial,
    textures: Mapping[str, Texture],
    *,
    scene_name: str = "sphere",
    engine: str = "cycles",
    samples: int = 1,
    resolution: int = 64,
    out: str | Path = "out.exr",
    uber: bool = False,
    n_lights: int = 3,
) -> RenderResult:
    """Render ``material`` on canonical scene ``scene_name`` and write ``out`` + ``out``.json."""
    import bpy

    from ..blender.nodes import GBUFFER_AOVS, build_material

    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: expected cycles or eevee")
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    canon = build_scene(scene_name, scene, n_lights=n_lights)
    mat = build_material(material, textures, lights=canon.lights, ambient=canon.ambient, gbuffer=True, uber=uber)
    canon.obj.data.materials.append(mat)
    layer = bpy.context.view_layer
    for name in GBUFFER_AOVS:
        aov = layer.aovs.add()
        aov.name = name
        aov.type = "COLOR"
    configure(scene, engine, samples, resolution)
    seconds["build"] = time.perf_counter() - t0

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        scene.render.filepath = str(Path(tmp) / "raw.exr")
        t1 = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        seconds["render"] = time.perf_counter() - t1
        raw = read_exr_channels(Path(tmp) / "raw.exr")
    layers = decode_layers(raw)
    description = describe_scene(canon, material, engine, samples, resolution, mat)
    write_exr(out, layers)
    json_path = out.with_suffix(".json")
    json_path.write_text(json.dumps(description, indent=2))
    return RenderResult(out, json_path, layers, description, seconds)


def read_exr_channels(path: Path) -> dict[str, np.ndarray]:
    """Every channel of every part of a (multi-part) EXR by full name, (H, W) float32, top row first."""
    oiio = openimageio()
    if oiio is None:
        raise RuntimeError("OpenImageIO is needed to read multi-part EXRs")
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise RuntimeError(f"{path}: cannot open: {oiio.geterror()}")
    channels: dict[str, np.ndarray] = {}
    try:
        part = 0
        while inp.seek_subimage(part, 0):
            spec = inp.spec()
            px = inp.read_image(part, 0, 0, spec.nchannels, "float")
            px = np.asarray(px, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
            for i, name in enumerate(spec.channelnames):
                channels[name] = px[..., i]
            part += 1
    finally:
        inp.close()
    return channels


def _find(raw: Mapping[str, np.ndarray], layer: str, chans: str) -> np.ndarray:
    out = []
    for c in chans:
        hits = [k for k in raw if k.endswith(f".{layer}.{c}") or k == f"{layer}.{c}"]
        if not hits:
            raise KeyError(f"render has no channel {layer}.{c} (has {sorted(raw)[:12]} ...)")
        out.append(raw[hits[0]])
    return np.stack(out, axis=-1)


def decode_layers(raw: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Blender's passes -> our LAYERS (hi + lo / 256 rebuilds each AOV vector)."""
    beauty = _find(raw, "Combined", "RGBA")

    def rebuilt(prefix: str) -> np.ndarray:
        hi = _find(raw, f"{prefix}_hi", "RGB").astype(np.float64)
        lo = _find(raw, f"{prefix}_lo", "RGB").astype(np.float64)
        return hi, hi + lo / 256.0

    _, pos = rebuilt("sp_pos")
    _, nrm = rebuilt("sp_nrm")
    uv_hi, uv = rebuilt("sp_uv")
    coverage = (uv_hi[..., 2:3] > 0.5).astype(np.float32)
    # lo of uv_hi's coverage channel is not part of UV; rebuild only U, V
    layers = {
        "Beauty": beauty.astype(np.float32),
        "Position": (pos * coverage).astype(np.float32),
        "Normal": (nrm * coverage).astype(np.float32),
        "UV": (uv[..., :2] * coverage).astype(np.float32),
        "Coverage": coverage,
    }
    return layers


def write_exr(path: Path, layers: Mapping[str, np.ndarray]) -> None:
    """One part, float32 channels named ``Layer.Channel`` (a multi-layer EXR)."""
    oiio = openimageio()
    names: list[str] = []
    planes: list[np.ndarray] = []
    for layer, chans in LAYERS.items():
        data = layers[layer]
        for i, c in enumerate(chans):
            names.append(f"{layer}.{c}")
            planes.append(data[..., i])
    px = np.ascontiguousarray(np.stack(planes, axis=-1), dtype=np.float32)
    h, w, n = px.shape
    spec = oiio.ImageSpec(w, h, n, "float")
    spec.channelnames = tuple(names)
    spec.attribute("compression", "zip")
    outp = oiio.ImageOutput.create(str(path))
    if outp is None or not outp.open(str(path), spec):
        raise RuntimeError(f"{path}: cannot write: {oiio.geterror()}")
    outp.write_image(px)
    outp.close()


def read_layers(path: str | Path) -> dict[str, np.ndarray]:
    """Read an EXR written by :func:`write_exr` back into LAYERS arrays."""
    raw = read_exr_channels(Path(path))
    return {layer: np.stack([raw[f"{layer}.{c}"] for c in chans], axis=-1) for layer, chans in LAYERS.items()}


def describe_scene(canon: Any, material: SourceMaterial, engine: str, samples: int, resolution: int,
                   mat: Any) -> dict[str, Any]:
    """OUT.json: everything needed to evaluate the model on the same samples."""
    from ..blender.lights import engine_light

    cam = canon.camera
    m = cam.matrix_world
    return {
        "format": "source-phong-render/1",
        "material": material.path,
        "profile": material.profile,
        "scene": canon.name,
        "engine": engine,
        "samples": samples,
        "resolution": [resolution, resolution],
        "camera": {
            "position": list(m.translation),
            "forward": list(-m.col[2].xyz),
            "up": list(m.col[1].xyz),
            "type": cam.data.type,
            "lens_mm": cam.data.lens,
            "sensor_width_mm": cam.data.sensor_width,
            "fov": 2.0 * math.atan(cam.data.sensor_width / (2.0 * cam.data.lens)),
        },
        "object": {"name": canon.obj.name, "location": list(canon.obj.matrix_world.translation)},
        "lights": [core_lights.light_to_dict(engine_light(o)) for o in canon.lights],
        "ambient_cube": [list(c) for c in canon.ambient.colors],
        "node_group": mat.get("source_phong_group", ""),
        "layers": {layer: [f"{layer}.{c}" for c in chans] for layer, chans in LAYERS.items()},
        "notes": "rows top first; Beauty is linear and premultiplied by alpha; UV v up (Blender)",
    }
