"""Import one VMT into the current .blend: read, resolve, decode, compile, record.

The operator, the batch command and drag and drop all come through ``import_vmt``. Importing
the same file again updates its material in place (users of the old material keep pointing at
it); images are shared through ``blender.images`` (one image per decoded file).
"""

from __future__ import annotations

import json
import os
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import bpy

from ..core.filesystem import check_vmt_file
from ..core.ingest import load
from ..core.params import SourceMaterial
from .lights import scene_lights, world_ambient
from .nodes.material import build_material
from .preferences import addon_preferences
from .proxies import apply_proxies


@dataclass
class ImportResult:
    material: Any  # bpy.types.Material
    source: SourceMaterial
    warnings: list[str] = field(default_factory=list)
    updated: bool = False  # an earlier import of the same file was updated
    missing: list[str] = field(default_factory=list)  # "role: engine path" of textures not found (stand-ins)


def material_key(path: str | Path) -> str:
    """What identifies "the same file" across imports: its resolved path."""
    path = Path(os.path.abspath(path))
    if path.is_symlink():
        return str(path.resolve())
    return str(_resolved_folder(str(path.parent)) / path.name)


@lru_cache(maxsize=1024)
def _resolved_folder(folder: str) -> Path:
    # Resolving costs a system call per path component: a batch resolves each folder once.
    return Path(folder).resolve()


def find_imported(path: str | Path) -> Any | None:
    """The material imported from ``path``, if any."""
    return _imported_as(material_key(path))


def _imported_as(key: str) -> Any | None:
    for mat in bpy.data.materials:
        if mat.get("source_phong_vmt") == key:
            return mat
    return None


def import_vmt(
    path: str | Path,
    *,
    context: Any = None,
    roots: Sequence[str | Path] | None = None,
    game: str | Path | None = None,
    profile: str | None = None,
    lights: Sequence[Any] | None = None,
    assign: bool = False,
    asset: bool = True,
    mode: str | None = None,
    loaded: tuple[SourceMaterial, dict[str, Any], list[str]] | None = None,
) -> ImportResult:
    """Import ``path`` as a Source-exact material; raise with a clear message on bad input.

    ``roots``/``profile`` default to the add-on preferences; ``lights`` default to the up to 4
    strongest lights of the scene; the ambient cube defaults to the world colour. ``asset``
    marks the node group as an asset with a preview (from the model, no render). ``mode``:
    "SOURCE" (Source-exact, default from the preferences) or "BLENDER" (Blender-lit).
    ``loaded``: what ``core.ingest.load`` returned for ``path`` (see :func:`prefetch`).
    """
    context = context or bpy.context
    prefs = addon_preferences(context)
    if roots is None:
        roots = [p for p in (prefs.game_paths.split(";") if prefs else []) if p.strip()]
    profile = profile or (prefs.profile if prefs else "sdk2013-mp")
    mode = (mode or (prefs.mode if prefs else "SOURCE")).upper()
    if mode not in ("SOURCE", "BLENDER"):
        raise ValueError(f"mode {mode!r}: expected SOURCE or BLENDER")
    scene = context.scene
    check_vmt_file(path)  # a readme, a VTF or binary data is refused, never imported best-effort
    if loaded is None:
        loaded = load(path, roots=roots, game=game, profile=profile)
    material, textures, warnings = loaded
    if lights is None:
        lights = scene_lights(scene) if scene is not None else []
    ambient = world_ambient(scene) if scene is not None else None
    name = Path(path).stem

    key = material_key(path)  # once: resolving a deep path costs a system call per component
    old = _imported_as(key)
    if mode == "SOURCE":
        mat = build_material(material, textures, lights=list(lights)[:4], ambient=ambient, name=name)
    else:
        from .nodes.blender_lit import build_blender_lit

        engine = "eevee" if scene is not None and scene.render.engine != "CYCLES" else "cycles"
        mat = build_blender_lit(material, textures, engine=engine, name=name)
    fps = scene.render.fps / scene.render.fps_base if scene is not None else 24.0
    warnings = warnings + apply_proxies(mat, material, fps, textures)  # proxies -> drivers
    if old is not None:
        old_name = old.name
        old.user_remap(mat)
        bpy.data.materials.remove(old)
        mat.name = old_name
    record(mat, path, material, warnings, key)
    mat["source_phong_mode"] = mode
    if hasattr(mat, "source_phong"):  # the add-on's panel settings (absent when not registered)
        mat.source_phong.mode = mode
    if asset and mode == "SOURCE":
        from .assets import mark_group_asset

        mark_group_asset(mat.node_tree.nodes["Source Phong"].node_tree, material, textures)
    if assign:
        for obj in context.selected_objects:
            if obj.type == "MESH":
                if obj.material_slots:
                    obj.material_slots[obj.active_material_index].material = mat
                else:
                    obj.data.materials.append(mat)
    if mat.users == 0:  # imported unassigned: a material with no users is dropped on save
        mat.use_fake_user = True
    missing = [f"{role}: {t.path}" for role, t in sorted(textures.items()) if t.stand_in and t.path]
    return ImportResult(mat, material, warnings, updated=old is not None, missing=missing)


def record(mat: Any, path: str | Path, material: SourceMaterial, warnings: Sequence[str],
           key: str | None = None) -> None:
    """What the panel shows: the file (``key``: its ``material_key`` when known), profile,
    warnings and unsupported parameters."""
    mat["source_phong_vmt"] = key or material_key(path)
    mat["source_phong_profile"] = material.profile
    mat["source_phong_warnings"] = "\n".join(warnings)
    mat["source_phong_unsupported"] = "\n".join(material.unsupported)
    mat["source_phong_params"] = json.dumps(
        {k: p.value for k, p in material.params.items()}, default=str, sort_keys=True
    )


def strongest_lights(scene: Any, at: tuple[float, float, float], limit: int = 4) -> list[Any]:
    """The ``limit`` lights that light point ``at`` the most, in engine units (colour × attenuation):
    the engine's own choice of its ≤ 4 local lights (spec §3) works the same way."""
    import numpy as np

    from ..core.lights import attenuation
    from .lights import engine_light

    candidates = scene_lights(scene, limit=10_000)
    point = np.asarray(at, dtype=np.float64).reshape(1, 3)

    def strength(obj: Any) -> float:
        light = engine_light(obj)
        return float(max(light.color) * attenuation(light, point)[0])

    return sorted(candidates, key=strength, reverse=True)[:limit]


def prefetch(paths: Iterable[Path], *, roots: Sequence[str | Path] = (), game: str | Path | None = None,
             profile: str = "sdk2013-mp", ahead: int = 8) -> Iterator[tuple[Path, Future]]:
    """Each path with its ``core.ingest.load`` (read, resolve, decode) running on a background
    thread, at most ``ahead`` files before the caller: a batch decodes the next textures while
    it builds the nodes of this material (``load`` is bpy-free; only this thread calls it)."""
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="ingest") as pool:
        queue: deque[tuple[Path, Future]] = deque()
        for path in paths:
            queue.append((path, pool.submit(load, path, roots=roots, game=game, profile=profile)))
            if len(queue) > ahead:
                yield queue.popleft()
        while queue:
            yield queue.popleft()
