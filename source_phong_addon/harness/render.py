"""Headless render of a material on a canonical scene: OUT.exr (G-buffer) + OUT.json (scene).

Blender renders with comparison settings (blender_headless.md: pixel-centre samples, Standard
view, no dither, transparent film) into a multi-part EXR. OUT.exr holds the channels of that
render the model needs, under Blender's own names, written by ``core.scene.write_exr``:
``ViewLayer.Combined.RGBA`` (beauty, linear, premultiplied) and AOVs as hi/lo pairs (EEVEE
stores AOVs as half floats: v = hi + lo/256): world position, UV, and the interpolated
per-vertex frame (vertex normal, tangent, the engine's binormal sign; spec §2.1), read from the
mesh's corner attributes (blender/mesh_frame.py: write_engine_frame) — never the node group's own shading
normal, so the model applies the normal map itself and a wrong group normal shows. Coverage
rides in the third channel of the UV's hi AOV, the binormal sign in that of its lo AOV.
OUT.json is the scene file of docs/formats.md (``core.scene.write_scene``): camera, lights in
engine units, ambient cube, material, profile and ``gbuffer.layers`` naming
those channels (``RENDER_LAYOUT``), so ``source-phong reference MATERIAL.vmt --scene OUT.json
--gbuffer OUT.exr --out REF.exr`` evaluates the model on exactly the same samples.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..core.model import GBuffer
from ..core.params import SourceMaterial
from ..core.scene import ChannelSpec, Scene, gbuffer_from_channels, read_exr, write_exr, write_scene
from ..core.texture import Texture
from .scenes import build_scene

_VL = "ViewLayer"
# where each G-buffer layer lives in OUT.exr (and in Blender's render): docs/formats.md §3
RENDER_LAYOUT: Mapping[str, ChannelSpec] = MappingProxyType({
    "beauty": ChannelSpec.plain(f"{_VL}.Combined", "RGBA"),
    "position": ChannelSpec.pair(f"{_VL}.sp_pos_hi", f"{_VL}.sp_pos_lo", "RGB"),
    "uv": ChannelSpec.pair(f"{_VL}.sp_uv_hi", f"{_VL}.sp_uv_lo", "RG"),
    "coverage": ChannelSpec.plain(f"{_VL}.sp_uv_hi", "B"),  # 1 where the mesh was hit
    "vertex_normal": ChannelSpec.pair(f"{_VL}.sp_vnrm_hi", f"{_VL}.sp_vnrm_lo", "RGB"),
    "tangent": ChannelSpec.pair(f"{_VL}.sp_tan_hi", f"{_VL}.sp_tan_lo", "RGB"),
    "binormal_sign": ChannelSpec.plain(f"{_VL}.sp_uv_lo", "B"),  # +-1, exact in half float
})
# the colour AOVs of RENDER_LAYOUT: 8 (EEVEE hung on 10 Value AOVs, blender_headless.md)
FRAME_AOVS = ("sp_pos_hi", "sp_pos_lo", "sp_uv_hi", "sp_uv_lo", "sp_vnrm_hi", "sp_vnrm_lo", "sp_tan_hi", "sp_tan_lo")
HI_STEP = 1.0 / 256.0  # hi = snap(v, 1/256), lo = (v - hi) * 256 (core.scene.split_hilo)
ENGINES = {"cycles": "CYCLES", "eevee": None}


@dataclass
class RenderResult:
    exr: Path
    json: Path
    layers: dict[str, np.ndarray]  # G-buffer layer (core.scene names) -> (H, W, C) float64, row 0 at the TOP
    scene: Scene
    node_group: str
    gbuffer: GBuffer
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
    mode: str = "source",
) -> RenderResult:
    """Render ``material`` on canonical scene ``scene_name`` and write ``out`` + ``out``.json.

    ``mode``: "source" (the group evaluates the engine's lighting) or "blender" (Blender-lit: the
    fitted BSDF lobe lit by the scene's Blender lights and world; approximate by design)."""
    import bpy

    from ..blender.nodes import build_material
    from .compare import opacity

    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: expected cycles or eevee")
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    canon = build_scene(scene_name, scene, n_lights=n_lights)
    if mode == "source":
        # configure() renders Cycles on the CPU, whose Linear filtering is the exact bilinear
        mat = build_material(material, textures, lights=canon.lights, ambient=canon.ambient, uber=uber,
                             engine=engine)
    elif mode == "blender":
        from ..blender.nodes.blender_lit import build_blender_lit

        mat = build_blender_lit(material, textures, engine=engine)
    else:
        raise ValueError(f"mode {mode!r}: expected source or blender")
    add_frame_aovs(mat)
    canon.obj.data.materials.append(mat)
    register_frame_aovs(bpy.context.view_layer)
    configure(scene, engine, samples, resolution)
    seconds["build"] = time.perf_counter() - t0

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        scene.render.filepath = str(Path(tmp) / "raw.exr")
        t1 = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        seconds["render"] = time.perf_counter() - t1
        raw = read_exr(Path(tmp) / "raw.exr")
        if opacity(material) != "opaque":
            canon.obj.data.materials[0] = frame_material()
            bpy.ops.render.render(write_still=True)
            raw = with_beauty(read_exr(Path(tmp) / "raw.exr"), raw)
            canon.obj.data.materials[0] = mat
    channels = {name: raw[name] for spec in RENDER_LAYOUT.values() for name in (*spec.channels, *spec.hi, *spec.lo)
                if name in raw}
    gbuffer, beauty = gbuffer_from_channels(channels, RENDER_LAYOUT, f"{engine} render")
    write_exr(out, channels)
    json_path = out.with_suffix(".json")
    description = scene_description(canon, material, engine, samples, resolution, mat, out.name)
    write_scene(description, json_path)
    layers = {"beauty": beauty, "position": gbuffer.position, "uv": gbuffer.uv,
              "coverage": gbuffer.coverage[..., None], "vertex_normal": gbuffer.vertex_normal,
              "tangent": gbuffer.tangent, "binormal_sign": gbuffer.binormal_sign[..., None]}
    return RenderResult(out, json_path, layers, description, mat.get("source_phong_group", ""), gbuffer, seconds)


def register_frame_aovs(view_layer: Any) -> None:
    """The view layer's colour AOVs that :func:`add_frame_aovs` writes (FRAME_AOVS)."""
    present = {aov.name for aov in view_layer.aovs}
    for name in FRAME_AOVS:
        if name not in present:
            aov = view_layer.aovs.add()
            aov.name = name
            aov.type = "COLOR"


def add_frame_aovs(mat: Any) -> None:
    """AOV outputs in ``mat`` for RENDER_LAYOUT: world position, mesh UV + coverage, and the
    interpolated per-vertex frame from the corner attributes of blender/mesh_frame.py: write_engine_frame,
    taken to world space (normals by the inverse transpose), as hi/lo pairs."""
    from ..blender.mesh_frame import TANGENT_ATTRIBUTE, TANGENT_W_ATTRIBUTE, VERTEX_NORMAL_ATTRIBUTE
    from ..blender.nodes.graph import Graph

    g = Graph(mat.node_tree)

    def attribute(name: str, output: str) -> Any:
        node = g.node("ShaderNodeAttribute", attribute_type="GEOMETRY")
        node.attribute_name = name
        return node.outputs[output]

    def to_world(vec: Any, kind: str) -> Any:
        node = g.node("ShaderNodeVectorTransform", vector_type=kind, convert_from="OBJECT", convert_to="WORLD")
        g.feed(node.inputs[0], vec)
        return node.outputs[0]

    def write(prefix: str, vec: Any, third: tuple[Any, Any] | None = None) -> None:
        hi = g.vmath("SNAP", vec, (HI_STEP, HI_STEP, HI_STEP))
        lo = g.vmath("SCALE", g.vmath("SUBTRACT", vec, hi), scale=256.0)
        for i, (suffix, value) in enumerate((("hi", hi), ("lo", lo))):
            if third is not None:
                x, y, _ = g.separate(value)
                value = g.combine(x, y, third[i])
            aov = g.node("ShaderNodeOutputAOV")
            aov.aov_name = f"{prefix}_{suffix}"
            g.feed(aov.inputs["Color"], value)

    write("sp_pos", g.node("ShaderNodeNewGeometry").outputs["Position"])
    write("sp_uv", g.node("ShaderNodeUVMap").outputs["UV"], (1.0, attribute(TANGENT_W_ATTRIBUTE, "Fac")))
    write("sp_vnrm", to_world(attribute(VERTEX_NORMAL_ATTRIBUTE, "Vector"), "NORMAL"))
    write("sp_tan", to_world(attribute(TANGENT_ATTRIBUTE, "Vector"), "VECTOR"))


def frame_material(name: str = "Source Phong G-buffer") -> Any:
    """An opaque material that writes only the AOVs of :func:`add_frame_aovs` (black emission).

    A surface that is not opaque writes no AOVs where it is (partly) transparent: EEVEE writes
    none for blended surfaces, Cycles none below its pass alpha threshold, and Cycles' OSL backend
    writes no shader AOVs at all. The G-buffer does not depend on the shading, so such renders
    take it from a second render of the same mesh, camera and pixel centres with this material
    (:func:`with_beauty` merges the two)."""
    import bpy

    from ..blender.nodes.material import new_material

    existing = bpy.data.materials.get(name)
    if existing is not None and existing.get("source_phong_frame_only"):
        return existing
    mat, g = new_material(name)
    g.links.new(g.node("ShaderNodeEmission").outputs[0], g.node("ShaderNodeOutputMaterial").inputs["Surface"])
    add_frame_aovs(mat)
    mat["source_phong_frame_only"] = True
    return mat


def with_beauty(frame: Mapping[str, np.ndarray], shaded: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The channels of a :func:`frame_material` render ``frame`` with the beauty of ``shaded``."""
    beauty = {*RENDER_LAYOUT["beauty"].channels}
    return {**{k: v for k, v in frame.items() if k not in beauty}, **{k: shaded[k] for k in beauty if k in shaded}}


def read_exr_channels(path: str | Path) -> dict[str, np.ndarray]:
    """Every channel of a (multi-part) EXR by name (core.scene.read_exr; kept for callers)."""
    return read_exr(path)


def decode_layers(raw: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A raw render's channels -> {"Beauty", "Position", "UV", "Coverage", "VertexNormal",
    "Tangent", "BinormalSign"} (H, W, C) float64 by RENDER_LAYOUT (hi + lo / 256), for callers
    that render themselves."""
    gbuffer, beauty = gbuffer_from_channels(raw, RENDER_LAYOUT, "render")
    return {"Beauty": beauty, "Position": gbuffer.position, "UV": gbuffer.uv,
            "Coverage": gbuffer.coverage[..., None], "VertexNormal": gbuffer.vertex_normal,
            "Tangent": gbuffer.tangent, "BinormalSign": gbuffer.binormal_sign[..., None]}


def describe_scene(canon: Any, material: SourceMaterial, engine: str, samples: int, resolution: int,
                   mat: Any, exr_name: str = "") -> dict[str, Any]:
    """The scene file's JSON object (core.scene.scene_to_dict of :func:`scene_description`)."""
    from ..core.scene import scene_to_dict

    return scene_to_dict(scene_description(canon, material, engine, samples, resolution, mat, exr_name))


def scene_description(canon: Any, material: SourceMaterial, engine: str, samples: int, resolution: int,
                      mat: Any, exr_name: str = "") -> Scene:
    """OUT.json (docs/formats.md §1): everything needed to evaluate the model on the same samples."""
    import bpy

    from ..blender.lights import engine_light
    from ..core.scene import Camera

    cam = canon.camera
    q = cam.matrix_world.to_quaternion()
    camera = Camera(
        position=tuple(float(v) for v in cam.matrix_world.translation),
        rotation=(q.w, q.x, q.y, q.z),
        projection="orthographic" if cam.data.type == "ORTHO" else "perspective",
        fov=float(cam.data.angle),
        sensor_fit=cam.data.sensor_fit,
        ortho_scale=float(cam.data.ortho_scale),
        clip_start=float(cam.data.clip_start),
        clip_end=float(cam.data.clip_end),
    )
    return Scene(
        camera=camera,
        lights=tuple(engine_light(o) for o in canon.lights),
        ambient_cube=canon.ambient,
        material=material.path,
        profile=material.profile,
        resolution=(resolution, resolution),
        engine=canon.scene.render.engine,
        gbuffer=RENDER_LAYOUT,
        gbuffer_file=exr_name,
        notes={"scene": canon.name, "samples": samples, "node_group": mat.get("source_phong_group", ""),
               "blender": bpy.app.version_string, "harness": engine,
               "object": {"name": canon.obj.name, "location": list(canon.obj.matrix_world.translation)},
               "rows": "top first; beauty linear, premultiplied by alpha; UV v up (Blender)"},
    )
