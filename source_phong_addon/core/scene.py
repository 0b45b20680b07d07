"""The two exchange formats between renders and the model (docs/formats.md):

* the **scene file** (JSON, ``"format": "source-phong-scene/1"``): camera, the ≤ 4 lights in engine
  units (with the Blender values they came from), the ambient cube, material, search roots,
  profile, resolution, engine, and where each G-buffer layer lives in the EXR (channel names);
* the **G-buffer / reference EXR**: a multi-layer (multi-part) float OpenEXR read and written
  through OpenImageIO (Blender's bundled one, ``core.oiio.openimageio()``). Channels are always
  found by *name* over every part, never by index or part order (Blender's order differs
  between engines). A layer may be stored as a hi/lo pair (EEVEE keeps AOVs as half floats):
  v = hi + lo/256.

Arrays are in image order: (H, W, …) with row 0 at the top of the image.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from .ambient_cube import AmbientCube
from .errors import SourcePhongError
from .lights import Light, light_from_dict, light_to_dict
from .model import TERMS, GBuffer, ModelResult
from .oiio import openimageio
from .params import vec3

SCENE_FORMAT = "source-phong-scene/1"
HILO_SCALE = 256.0  # v = hi + lo / HILO_SCALE (spec: blender_headless.md, EEVEE half-float AOVs)

# G-buffer layers and how many values each holds per pixel.
LAYER_WIDTH: Mapping[str, int] = MappingProxyType({
    "beauty": 4,  # the render (linear RGBA), optional: only for comparisons
    "position": 3,  # world position
    "normal": 3,  # the shading normal the node group used (world, unit)
    "uv": 2,  # Blender UV (v = 0 at the bottom)
    "coverage": 1,  # > 0.5 where the object covers the pixel
    "vertex_normal": 3,  # optional, for the model's own normal mapping (spec §2.2)
    "tangent": 3,
    "binormal_sign": 1,
})
REQUIRED_LAYERS = ("position", "uv")


@dataclass(frozen=True)
class ChannelSpec:
    """Where one G-buffer layer lives: plain channels, or hi/lo pairs (v = hi + lo/256)."""

    channels: tuple[str, ...] = ()
    hi: tuple[str, ...] = ()
    lo: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("channels", "hi", "lo"):
            object.__setattr__(self, name, tuple(str(c) for c in getattr(self, name)))
        if bool(self.channels) == bool(self.hi):
            raise SourcePhongError("a G-buffer layer needs either 'channels' or a 'hi'/'lo' pair")
        if self.hi and len(self.hi) != len(self.lo):
            raise SourcePhongError(f"hi/lo pair of different lengths: {self.hi} / {self.lo}")

    @property
    def width(self) -> int:
        return len(self.channels or self.hi)

    def to_dict(self) -> dict[str, list[str]]:
        return {"channels": list(self.channels)} if self.channels else {"hi": list(self.hi), "lo": list(self.lo)}

    @classmethod
    def plain(cls, prefix: str, suffixes: str) -> ChannelSpec:
        return cls(channels=tuple(f"{prefix}.{s}" for s in suffixes))

    @classmethod
    def pair(cls, hi_prefix: str, lo_prefix: str, suffixes: str) -> ChannelSpec:
        return cls(hi=tuple(f"{hi_prefix}.{s}" for s in suffixes), lo=tuple(f"{lo_prefix}.{s}" for s in suffixes))


# Blender-style names (pass "ViewLayer.<pass>.<channel>", shader AOVs "ViewLayer.<aov>.R/G/B").
DEFAULT_LAYOUT: Mapping[str, ChannelSpec] = MappingProxyType({
    "beauty": ChannelSpec.plain("ViewLayer.Combined", "RGBA"),
    "position": ChannelSpec.plain("ViewLayer.Position", "XYZ"),
    "normal": ChannelSpec.plain("ViewLayer.sp_normal", "RGB"),
    "uv": ChannelSpec.plain("ViewLayer.sp_uv", "RG"),
    "coverage": ChannelSpec.plain("ViewLayer.Combined", "A"),
})

REFERENCE_LAYERS = {"Reference": "RGBA", "Diffuse": "RGB", "Specular": "RGB", "Rim": "RGB", "Envmap": "RGB",
                    "SelfIllum": "RGB", "Normal": "XYZ"}
TERM_LAYER = {"diffuse": "Diffuse", "specular": "Specular", "rim": "Rim", "envmap": "Envmap", "selfillum": "SelfIllum"}


@dataclass(frozen=True)
class Camera:
    """The render camera. The model only needs ``position`` (V = normalize(E - P), spec §2.1, for
    orthographic renders too); the rest lets anyone rebuild the render."""

    position: tuple[float, float, float]
    rotation: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)  # world quaternion w, x, y, z
    projection: str = "perspective"  # or "orthographic"
    fov: float = 2.0 * math.atan(18.0 / 50.0)  # radians, along the sensor fit (Blender's camera angle)
    sensor_fit: str = "AUTO"
    ortho_scale: float = 1.0
    clip_start: float = 0.01
    clip_end: float = 1000.0


@dataclass(frozen=True)
class Scene:
    camera: Camera
    lights: tuple[Light, ...] = ()
    ambient_cube: AmbientCube = field(default_factory=AmbientCube.black)
    material: str = ""  # the VMT, as given to the render
    roots: tuple[str, ...] = ()  # search roots (relative ones are relative to the scene file)
    profile: str = "sdk2013-mp"
    resolution: tuple[int, int] = (0, 0)  # width, height
    engine: str = ""  # e.g. CYCLES, BLENDER_EEVEE_NEXT, model
    gbuffer: Mapping[str, ChannelSpec] = field(default_factory=lambda: DEFAULT_LAYOUT)
    gbuffer_file: str = ""  # optional; relative to the scene file
    notes: Mapping[str, Any] = field(default_factory=dict)


# --- JSON scene --------------------------------------------------------------------------------------


def _vec(value: Any, n: int, where: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise SourcePhongError(f"{where}: expected {n} numbers, got {value!r}") from None
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise SourcePhongError(f"{where}: expected {n} finite numbers, got {value!r}")
    return out


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    cam = scene.camera
    out: dict[str, Any] = {
        "format": SCENE_FORMAT,
        "engine": scene.engine,
        "resolution": list(scene.resolution),
        "camera": {
            "position": list(cam.position), "rotation": list(cam.rotation), "projection": cam.projection,
            "fov": cam.fov, "sensor_fit": cam.sensor_fit, "ortho_scale": cam.ortho_scale,
            "clip_start": cam.clip_start, "clip_end": cam.clip_end,
        },
        "lights": [light_to_dict(light) for light in scene.lights],
        "ambient_cube": [list(c) for c in scene.ambient_cube.colors],
        "material": scene.material,
        "roots": list(scene.roots),
        "profile": scene.profile,
        "gbuffer": {"file": scene.gbuffer_file, "layers": {k: v.to_dict() for k, v in scene.gbuffer.items()}},
    }
    if scene.notes:
        out["notes"] = dict(scene.notes)
    return out


def scene_from_dict(data: Any, where: str = "scene") -> Scene:
    """Parse and check a scene description; errors name ``where`` and the key path."""
    if not isinstance(data, Mapping):
        raise SourcePhongError(f"{where}: expected a JSON object, got {type(data).__name__}")
    if data.get("format") != SCENE_FORMAT:
        raise SourcePhongError(f"{where}: format: expected {SCENE_FORMAT!r}, got {data.get('format')!r}")
    known = {"format", "engine", "resolution", "camera", "lights", "ambient_cube", "material", "roots", "profile",
             "gbuffer", "notes"}
    if set(data) - known:
        raise SourcePhongError(f"{where}: unknown keys {sorted(set(data) - known)}")
    cam = data.get("camera")
    if not isinstance(cam, Mapping) or "position" not in cam:
        raise SourcePhongError(f"{where}: camera: expected an object with a position")
    cam_known = {"position", "rotation", "projection", "fov", "sensor_fit", "ortho_scale", "clip_start", "clip_end"}
    if set(cam) - cam_known:
        raise SourcePhongError(f"{where}: camera: unknown keys {sorted(set(cam) - cam_known)}")
    projection = str(cam.get("projection", "perspective"))
    if projection not in ("perspective", "orthographic"):
        raise SourcePhongError(f"{where}: camera.projection: expected 'perspective' or 'orthographic', "
                               f"got {projection!r}")
    position = vec3(_vec(cam["position"], 3, f"{where}: camera.position"))
    qw, qx, qy, qz = _vec(cam.get("rotation", (1, 0, 0, 0)), 4, f"{where}: camera.rotation")
    camera = Camera(
        position=position,
        rotation=(qw, qx, qy, qz),
        projection=projection,
        fov=_vec([cam.get("fov", Camera.fov)], 1, f"{where}: camera.fov")[0],
        sensor_fit=str(cam.get("sensor_fit", "AUTO")),
        ortho_scale=_vec([cam.get("ortho_scale", 1.0)], 1, f"{where}: camera.ortho_scale")[0],
        clip_start=_vec([cam.get("clip_start", 0.01)], 1, f"{where}: camera.clip_start")[0],
        clip_end=_vec([cam.get("clip_end", 1000.0)], 1, f"{where}: camera.clip_end")[0],
    )
    lights_data = data.get("lights", [])
    if not isinstance(lights_data, list):
        raise SourcePhongError(f"{where}: lights: expected a list")
    if len(lights_data) > 4:
        raise SourcePhongError(f"{where}: lights: {len(lights_data)} lights, the engine takes at most 4 (spec §3)")
    lights = tuple(light_from_dict(item, f"{where}: lights[{i}]") for i, item in enumerate(lights_data))
    cube_data = data.get("ambient_cube", [[0.0, 0.0, 0.0]] * 6)
    if not isinstance(cube_data, list) or len(cube_data) != 6:
        raise SourcePhongError(f"{where}: ambient_cube: expected 6 colours (+X,-X,+Y,-Y,+Z,-Z)")
    cube = AmbientCube(tuple(vec3(_vec(c, 3, f"{where}: ambient_cube[{i}]")) for i, c in enumerate(cube_data)))
    res = data.get("resolution", [0, 0])
    if not (isinstance(res, list) and len(res) == 2 and all(isinstance(v, int) and v >= 0 for v in res)):
        raise SourcePhongError(f"{where}: resolution: expected [width, height] (non-negative integers), got {res!r}")
    gb = data.get("gbuffer", {})
    if not isinstance(gb, Mapping):
        raise SourcePhongError(f"{where}: gbuffer: expected an object")
    layers_data = gb.get("layers", {k: v.to_dict() for k, v in DEFAULT_LAYOUT.items()})
    if not isinstance(layers_data, Mapping):
        raise SourcePhongError(f"{where}: gbuffer.layers: expected an object")
    layout: dict[str, ChannelSpec] = {}
    for name, spec in layers_data.items():
        w = f"{where}: gbuffer.layers.{name}"
        if name not in LAYER_WIDTH:
            raise SourcePhongError(f"{w}: unknown layer (expected one of {sorted(LAYER_WIDTH)})")
        if not isinstance(spec, Mapping) or set(spec) - {"channels", "hi", "lo"}:
            raise SourcePhongError(f"{w}: expected {{'channels': [...]}} or {{'hi': [...], 'lo': [...]}}")
        try:
            cs = ChannelSpec(tuple(spec.get("channels", ())), tuple(spec.get("hi", ())), tuple(spec.get("lo", ())))
        except (TypeError, ValueError) as exc:
            raise SourcePhongError(f"{w}: {exc}") from None
        if cs.width != LAYER_WIDTH[name]:
            raise SourcePhongError(f"{w}: expected {LAYER_WIDTH[name]} channels, got {cs.width}")
        layout[name] = cs
    roots = data.get("roots", [])
    if not isinstance(roots, list) or not all(isinstance(r, str) for r in roots):
        raise SourcePhongError(f"{where}: roots: expected a list of folder paths")
    notes = data.get("notes", {})
    return Scene(
        camera=camera, lights=lights, ambient_cube=cube, material=str(data.get("material", "")),
        roots=tuple(roots), profile=str(data.get("profile", "sdk2013-mp")), resolution=(res[0], res[1]),
        engine=str(data.get("engine", "")), gbuffer=MappingProxyType(layout), gbuffer_file=str(gb.get("file", "")),
        notes=notes if isinstance(notes, Mapping) else {"value": notes},
    )


def read_scene(path: str | Path) -> Scene:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SourcePhongError(f"{path}: cannot read the scene file: {exc.strerror or exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SourcePhongError(f"{path}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}") from None
    return scene_from_dict(data, str(path))


def write_scene(scene: Scene, path: str | Path) -> None:
    Path(path).write_text(json.dumps(scene_to_dict(scene), indent=2) + "\n", encoding="utf-8")


def resolve_roots(scene: Scene, scene_path: str | Path) -> list[Path]:
    """The scene's search roots, relative ones taken from the scene file's folder."""
    base = Path(scene_path).resolve().parent
    return [p if p.is_absolute() else base / p for p in (Path(r) for r in scene.roots)]


# --- multi-layer EXR ---------------------------------------------------------------------------------


def _oiio():
    oiio = openimageio()
    if oiio is None:
        raise RuntimeError("OpenImageIO is not available (it ships with bpy >= 4.5; pip install OpenImageIO)")
    return oiio


def read_exr(path: str | Path) -> dict[str, np.ndarray]:
    """Every channel of every part (subimage), by full channel name, as float32 (H, W)."""
    oiio = _oiio()
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise SourcePhongError(f"{path}: cannot open as an image: {oiio.geterror()}")
    out: dict[str, np.ndarray] = {}
    try:
        sub = 0
        while inp.seek_subimage(sub, 0):
            spec = inp.spec()
            pixels = inp.read_image(sub, 0, 0, spec.nchannels, "float")
            if pixels is None:
                raise SourcePhongError(f"{path}: part {sub}: cannot read pixels: {inp.geterror()}")
            pixels = np.asarray(pixels, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
            for i, name in enumerate(spec.channelnames):
                out.setdefault(name, pixels[..., i].copy())
            sub += 1
    finally:
        inp.close()
    return out


def write_exr(path: str | Path, channels: Mapping[str, np.ndarray], half: bool = False) -> None:
    """Write channels (full names, each (H, W)) as a multi-part EXR: one part per layer, the layer
    being the name up to its last '.' (as Blender writes them). float32, or half with ``half``."""
    oiio = _oiio()
    parts: dict[str, list[str]] = {}
    for name in channels:
        parts.setdefault(name.rpartition(".")[0] or name, []).append(name)
    shapes = {np.shape(a) for a in channels.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise SourcePhongError(f"{path}: every channel must be (H, W) of one size, got {sorted(shapes)}")
    height, width = next(iter(shapes))
    fmt = oiio.HALF if half else oiio.FLOAT
    specs = []
    for part, names in parts.items():
        spec = oiio.ImageSpec(width, height, len(names), fmt)
        spec.channelnames = tuple(names)
        spec.attribute("oiio:subimagename", part)
        spec.attribute("compression", "zip")
        specs.append(spec)
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise SourcePhongError(f"{path}: cannot create: {oiio.geterror()}")
    try:
        if not out.open(str(path), specs):
            raise SourcePhongError(f"{path}: cannot open for writing: {out.geterror()}")
        for i, names in enumerate(parts.values()):
            if i and not out.open(str(path), specs[i], "AppendSubimage"):
                raise SourcePhongError(f"{path}: cannot append part {i}: {out.geterror()}")
            data = np.stack([np.asarray(channels[n], dtype=np.float32) for n in names], axis=-1)
            if not out.write_image(np.ascontiguousarray(data)):
                raise SourcePhongError(f"{path}: cannot write part {i}: {out.geterror()}")
    finally:
        out.close()


def _layer(channels: Mapping[str, np.ndarray], name: str, spec: ChannelSpec, source: str) -> np.ndarray:
    def get(ch: str) -> np.ndarray:
        if ch not in channels:
            have = ", ".join(sorted(channels)[:40])
            raise SourcePhongError(f"{source}: channel {ch!r} of G-buffer layer {name!r} not found; "
                                   f"the file has: {have}")
        return channels[ch].astype(np.float64)

    if spec.channels:
        return np.stack([get(c) for c in spec.channels], axis=-1)
    return np.stack([get(h) + get(lo) / HILO_SCALE for h, lo in zip(spec.hi, spec.lo, strict=True)], axis=-1)


def gbuffer_from_channels(channels: Mapping[str, np.ndarray], layout: Mapping[str, ChannelSpec] = DEFAULT_LAYOUT,
                          source: str = "G-buffer") -> tuple[GBuffer, np.ndarray | None]:
    """The model's GBuffer (and the beauty RGBA, if the layout names one) from named channels."""
    for name in REQUIRED_LAYERS:
        if name not in layout:
            raise SourcePhongError(f"{source}: the layout has no {name!r} layer")
    if "normal" not in layout and not {"vertex_normal", "tangent"} <= set(layout):
        raise SourcePhongError(f"{source}: the layout needs 'normal' or 'vertex_normal' + 'tangent'")
    data = {name: _layer(channels, name, spec, source) for name, spec in layout.items() if name != "beauty"}
    beauty_spec = layout.get("beauty")
    if beauty_spec is not None and all(c in channels for c in (*beauty_spec.channels, *beauty_spec.hi,
                                                                *beauty_spec.lo)):
        data["beauty"] = _layer(channels, "beauty", beauty_spec, source)  # optional: comparisons only
    gb = GBuffer(
        position=data["position"], uv=data["uv"], normal=data.get("normal"),
        vertex_normal=data.get("vertex_normal"), tangent=data.get("tangent"),
        binormal_sign=None if "binormal_sign" not in data else data["binormal_sign"][..., 0],
        coverage=None if "coverage" not in data else data["coverage"][..., 0],
    )
    return gb, data.get("beauty")


def read_gbuffer(path: str | Path, layout: Mapping[str, ChannelSpec] = DEFAULT_LAYOUT
                 ) -> tuple[GBuffer, np.ndarray | None]:
    return gbuffer_from_channels(read_exr(path), layout, str(path))


def split_hilo(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """hi = snap(v*256)/256, lo = (v - hi)*256: both survive half-float storage (v = hi + lo/256)."""
    v = np.asarray(values, dtype=np.float64)
    hi = np.round(v * HILO_SCALE) / HILO_SCALE
    return hi, (v - hi) * HILO_SCALE


def gbuffer_channels(gbuffer: GBuffer, layout: Mapping[str, ChannelSpec] = DEFAULT_LAYOUT,
                     beauty: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Named (H, W) channels of a GBuffer for :func:`write_exr`, following ``layout``."""
    values = {
        "position": gbuffer.position, "uv": gbuffer.uv, "normal": gbuffer.normal,
        "vertex_normal": gbuffer.vertex_normal, "tangent": gbuffer.tangent,
        "binormal_sign": None if gbuffer.binormal_sign is None else np.asarray(gbuffer.binormal_sign)[..., None],
        "coverage": None if gbuffer.coverage is None else gbuffer.coverage[..., None],
        "beauty": beauty,
    }
    out: dict[str, np.ndarray] = {}
    for name, spec in layout.items():
        v = values.get(name)
        if v is None:
            continue
        v = np.asarray(v, dtype=np.float64)
        if v.ndim != 3:
            raise SourcePhongError(f"G-buffer layer {name!r}: expected (H, W, {spec.width}), got {v.shape}")
        if spec.channels:
            for i, ch in enumerate(spec.channels):
                out.setdefault(ch, v[..., i])  # one channel may serve two layers (Combined.A)
        else:
            hi, lo = split_hilo(v)
            for i, (h, lo_name) in enumerate(zip(spec.hi, spec.lo, strict=True)):
                out[h], out[lo_name] = hi[..., i], lo[..., i]
    return out


def write_gbuffer(path: str | Path, gbuffer: GBuffer, layout: Mapping[str, ChannelSpec] = DEFAULT_LAYOUT,
                  beauty: np.ndarray | None = None, half: bool = False) -> None:
    write_exr(path, gbuffer_channels(gbuffer, layout, beauty), half=half)


def reference_channels(result: ModelResult) -> dict[str, np.ndarray]:
    """The reference EXR's channels: Reference.RGBA, one RGB layer per term, Normal.XYZ."""
    out = {f"Reference.{c}": result.rgb[..., i] for i, c in enumerate("RGB")}
    out["Reference.A"] = result.alpha
    if result.terms is not None:
        for term in TERMS:
            for i, c in enumerate("RGB"):
                out[f"{TERM_LAYER[term]}.{c}"] = result.terms[term][..., i]
    if result.normal is not None:
        for i, c in enumerate("XYZ"):
            out[f"Normal.{c}"] = result.normal[..., i]
    return out


def write_reference(path: str | Path, result: ModelResult) -> None:
    if result.rgb.ndim != 3:
        raise SourcePhongError(f"{path}: a reference image needs (H, W) pixels, got {result.rgb.shape[:-1]}")
    write_exr(path, reference_channels(result))


# --- an analytic G-buffer ----------------------------------------------------------------------------


def analytic_sphere(width: int = 64, height: int = 64, radius: float = 1.0, distance: float = 4.0,
                    fov: float = math.radians(40.0)) -> tuple[GBuffer, Camera]:
    """A ray-cast sphere at the origin seen from (0, -distance, 0) looking +Y, Z up (Source axes).

    Every vector is exact: position, normal = vertex normal, lat-long UV (u = atan2(y, x)/2pi + 0.5,
    v = 0.5 + asin(n.z)/pi), tangent d/du = (-sin phi, cos phi, 0), binormal sign -1: the
    engine's binormal cross(N, S)·w points toward D3D +v, i.e. down (docs/formats.md §5).
    ``fov`` spans the larger image side. Pixel centres.
    """
    aspect = width / height
    t = math.tan(fov / 2.0)
    sx, sy = (t, t / aspect) if width >= height else (t * aspect, t)
    xs = ((np.arange(width) + 0.5) / width * 2.0 - 1.0) * sx
    ys = (1.0 - (np.arange(height) + 0.5) / height * 2.0) * sy  # row 0 at the top
    gx, gy = np.meshgrid(xs, ys)
    d = np.stack([gx, np.ones_like(gx), gy], axis=-1)  # right = +X, forward = +Y, up = +Z
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    eye = np.array([0.0, -distance, 0.0])
    b = d @ eye
    disc = b * b - (eye @ eye - radius * radius)
    hit = disc > 0.0
    tt = np.where(hit, -b - np.sqrt(np.maximum(disc, 0.0)), 0.0)
    p = np.where(hit[..., None], eye + tt[..., None] * d, 0.0)
    n = np.where(hit[..., None], p / radius, np.array([0.0, -1.0, 0.0]))
    phi = np.arctan2(n[..., 1], n[..., 0])
    uv = np.stack([phi / (2 * math.pi) + 0.5, 0.5 + np.arcsin(np.clip(n[..., 2], -1, 1)) / math.pi], axis=-1)
    tangent = np.stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=-1)
    gb = GBuffer(position=p, uv=uv, normal=n, vertex_normal=n, tangent=tangent,
                 binormal_sign=-np.ones(hit.shape), coverage=hit.astype(np.float64))
    s = math.sqrt(0.5)
    camera = Camera(position=tuple(eye), rotation=(s, s, 0.0, 0.0), projection="perspective", fov=fov)
    return gb, camera

