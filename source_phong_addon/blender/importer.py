"""Import one VMT into the current .blend: read, resolve, decode, compile, record.

The operator, the batch command and drag and drop all come through ``import_vmt``. Importing
the same file again updates its material in place (users of the old material keep pointing at
it); images are shared through ``blender.images`` (one image per decoded file).
"""

from __future__ import annotations

import json
import os
import re
from collections import deque
from collections.abc import Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import bpy

from ..core.filesystem import check_vmt_file
from ..core.ingest import load
from ..core.params import SourceMaterial
from .lights import approximated_lights, scene_lights, unsupported_lights, world_ambient_notes
from .nodes.material import build_material
from .preferences import addon_preferences, missing_mode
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
    into: Any = None,
    key: str | None = None,
    engine_name: bool = False,
    reset: bool = False,
) -> ImportResult:
    """Import ``path`` as a Source-exact material; raise with a clear message on bad input.

    ``roots``/``profile`` default to the add-on preferences; ``lights`` default to the up to 4
    strongest lights of the scene; the ambient cube defaults to the world colour. ``asset``
    marks the node group as an asset with a preview (from the model, no render). ``mode``:
    "SOURCE" (Source-exact, default from the preferences) or "BLENDER" (Blender-lit).
    ``loaded``: what ``core.ingest.load`` returned for ``path`` (see :func:`prefetch`).

    The material is rebuilt in place (same datablock and name, every user kept) when it is
    ``into``, an earlier import of the same file, or a material of the same name not imported
    from another file (a model's slot named after the VMT). ``key``: what identifies the file
    when it is not a plain path (a VMT inside a VPK: ``core.game_materials.load_located``).
    ``engine_name``: name a new material by its engine path (``models/x/y``, as SourceIO and
    Blender Source Tools do) instead of the file's stem. A rebuild keeps the user's edits since
    the last build (group inputs set to other values, nodes they added and their links) unless
    ``reset``.
    """
    context = context or bpy.context
    roots, profile, mode = _settings(context, roots, profile, mode)
    scene = context.scene
    if key is None:
        check_vmt_file(path)  # a readme, a VTF or binary data is refused, never imported best-effort
        key = material_key(path)  # once: resolving a deep path costs a system call per component
    if loaded is None:
        loaded = load(path, roots=roots, game=game, profile=profile, missing=missing_mode(context))
    material, textures, warnings = loaded
    light_notes: list[str] = []
    if lights is None:
        lights, light_notes = default_lights(context, assign)
    ambient, world_notes = world_ambient_notes(scene) if scene is not None else (None, [])
    light_notes += world_notes
    engine = engine_path(path)
    name = _new_name(path, engine, engine_name)
    target = into or _imported_as(key) or _same_name(name, key)
    edits = _user_edits(target) if target is not None and not reset else None
    backup = target.copy() if target is not None else None  # what a failed rebuild restores
    mark = _high_water()
    try:
        with _building_into(target, edits):
            if mode == "SOURCE":
                mat = build_material(material, textures, lights=list(lights)[:4], ambient=ambient, name=name,
                                     engine_frame=target is not None and target.get("source_phong_frame") == "engine")
            else:
                from .nodes.blender_lit import build_blender_lit

                kind = "eevee" if scene is not None and scene.render.engine != "CYCLES" else "cycles"
                mat = build_blender_lit(material, textures, engine=kind, name=name)
        warnings = _finish(mat, path, material, textures, warnings + light_notes, key=key, engine=engine, mode=mode,
                           lights=lights, edits=edits, scene=scene, asset=asset)
    except BaseException:  # all or nothing: nothing new is left behind, the old material comes back
        _rollback(mark)
        if backup is not None:
            _restore(target, backup)
        raise
    if backup is not None:
        bpy.data.materials.remove(backup)
    if assign:
        _assign_to_selected(context, mat)
    if mat.users == 0:  # imported unassigned: a material with no users is dropped on save
        mat.use_fake_user = True
    return ImportResult(mat, material, warnings, updated=target is not None, missing=missing_textures(textures))


MISSING_KEY = "source_phong_missing"  # "role: path" lines: the textures bound as stand-ins


def missing_textures(textures: Mapping[str, Any]) -> list[str]:
    """"role: path" of each texture the VMT names that was not found (or refused, or not
    decodable), bound as the error texture or the neutral stand-in. ``env_cubemap`` is not one:
    it names the map's cubemap, which no file holds (``core.textures``)."""
    return [f"{role}: {t.path}" for role, t in sorted(textures.items())
            if t.stand_in and t.path and not (role == "envmap" and t.path == "env_cubemap")]


def _settings(context: Any, roots: Sequence[str | Path] | None, profile: str | None,
              mode: str | None) -> tuple[Sequence[str | Path], str, str]:
    """Search roots, profile and mode: the caller's, else the add-on preferences'."""
    prefs = addon_preferences(context)
    if roots is None:
        roots = prefs.search_paths() if prefs else []
    profile = profile or (prefs.profile if prefs else "sdk2013-mp")
    mode = (mode or (prefs.mode if prefs else "SOURCE")).upper()
    if mode not in ("SOURCE", "BLENDER"):
        raise ValueError(f"mode {mode!r}: expected SOURCE or BLENDER")
    return roots, profile, mode


def _new_name(path: str | Path, engine: str | None, engine_name: bool) -> str:
    """The engine path (``models/x/y``, as SourceIO and Blender Source Tools name materials) when
    asked and it fits Blender's 63-character names, else the file's stem."""
    name = engine[:-4].removeprefix("materials/") if engine_name and engine else Path(path).stem
    return name if len(name) <= 63 else Path(path).stem


def _assign_to_selected(context: Any, mat: Any) -> None:
    """``mat`` into the active slot of each selected mesh (a new slot where it has none)."""
    for obj in context.selected_objects:
        if obj.type == "MESH":
            if obj.material_slots:
                obj.material_slots[obj.active_material_index].material = mat
            else:
                obj.data.materials.append(mat)


def _finish(mat: Any, path: str | Path, material: SourceMaterial, textures: Mapping[str, Any], warnings: Sequence[str],
            *, key: str, engine: str | None, mode: str, lights: Sequence[Any], edits: Any, scene: Any,
            asset: bool) -> list[str]:
    """After the nodes are built: proxies as drivers, what the panel shows, the user's edits put
    back, the engine path and the asset mark. Returns the warnings with the proxies' added."""
    fps = scene.render.fps / scene.render.fps_base if scene is not None else 24.0
    warnings = list(warnings) + apply_proxies(mat, material, fps, textures)  # proxies -> drivers
    if mode == "SOURCE":
        warnings += approximated_lights(list(lights)[:4])  # the lights the group is fed
    record(mat, path, material, warnings, key)
    mat[MISSING_KEY] = "\n".join(missing_textures(textures))
    _record_build(mat, edits.kept if edits is not None else set())
    _reapply(mat, edits)
    if engine:
        mat["source_phong_engine_path"] = engine
        if "full_path" not in mat:  # SourceIO's name for it: its own lookups find this material
            mat["full_path"] = engine[:-4].removeprefix("materials/")
    mat["source_phong_mode"] = mode
    if hasattr(mat, "source_phong"):  # the add-on's panel settings (absent when not registered)
        mat.source_phong.mode = mode
        bound = list(lights)[:4] if mode == "SOURCE" else []
        for i in range(4):  # the panel shows the lights the drivers are bound to
            setattr(mat.source_phong, f"light_{i}", bound[i] if i < len(bound) else None)
    if asset and mode == "SOURCE":
        from .assets import mark_group_asset

        mark_group_asset(mat.node_tree.nodes["Source Phong"].node_tree, material, textures)
    return warnings


def default_lights(context: Any, assign: bool = False) -> tuple[list[Any], list[str]]:
    """The lights an import feeds, the engine's way (spec §3): the 4 strongest visible point,
    spot and sun lights at the object (the first selected mesh when assigning, else the world
    origin), and a line for each light left out (beyond 4, or a kind the engine lacks)."""
    scene = context.scene
    if scene is None:
        return [], []
    at = (0.0, 0.0, 0.0)
    if assign:
        target = next((o for o in context.selected_objects if o.type == "MESH"), None)
        if target is not None:
            at = tuple(target.matrix_world.translation)
    candidates = scene_lights(scene, limit=10_000)
    chosen = strongest_lights(scene, at) if len(candidates) > 4 else candidates
    notes = unsupported_lights(scene)
    notes += [f"light {o.name!r} is left out: the engine feeds at most 4 lights (spec §3), the strongest at "
              "the object; the rest only reach its ambient cube" for o in candidates if o not in chosen]
    return chosen, notes


def engine_path(path: str | Path) -> str | None:
    """``.../materials/models/x.vmt`` -> ``materials/models/x.vmt`` (the nearest ``materials``
    folder, as the engine names it; also for ``archive_dir.vpk/materials/...``), or None."""
    parts = Path(path).parts
    for i in range(len(parts) - 1, -1, -1):
        if parts[i].lower() == "materials" and i < len(parts) - 1:
            return "/".join(parts[i:]).lower()
    return None


def _same_name(name: str, key: str) -> Any | None:
    """A local material called ``name`` that was not imported from another file: re-used, so
    that importing ``hands.vmt`` beside a model's ``hands`` slot shades that slot (no ``hands.001``)."""
    mat = bpy.data.materials.get(name)
    if mat is None or mat.library is not None or mat.get("source_phong_vmt", key) != key:
        return None
    return mat


BUILT_KEY = "source_phong_built"  # JSON: the names of the nodes the last build created
INPUTS_KEY = "source_phong_inputs"  # JSON: the group inputs as that build set them
_SCENE_INPUTS = ("Light ", "Ambient ")  # fed from the scene's lights and world on every build
_NODE_PATH = re.compile(r'^nodes\["((?:[^"\\]|\\.)*)"\]')


@dataclass
class _Edits:
    """What the user changed since the last build: group inputs set to other values, the nodes
    they added (kept in the tree) and the links between those and the built nodes."""

    inputs: dict[str, Any] = field(default_factory=dict)
    kept: set[str] = field(default_factory=set)
    links: list[tuple[str, str, str, str, str, str]] = field(default_factory=list)


def _group_inputs(mat: Any) -> dict[str, Any]:
    """The Source Phong group node's unlinked inputs (not the scene-fed ones), by socket name."""
    node = mat.node_tree.nodes.get("Source Phong") if mat.node_tree is not None else None
    if node is None:
        return {}
    out: dict[str, Any] = {}
    for socket in node.inputs:
        if socket.is_linked or socket.name.startswith(_SCENE_INPUTS) or not hasattr(socket, "default_value"):
            continue
        value = socket.default_value
        out[socket.name] = list(value) if hasattr(value, "__len__") else value
    return out


def _user_edits(mat: Any) -> _Edits | None:
    """The edits on a material we built before (None when it carries no record of a build)."""
    try:
        built = set(json.loads(mat.get(BUILT_KEY, "")))
        as_built = json.loads(mat.get(INPUTS_KEY, ""))
    except (TypeError, ValueError):
        return None
    if mat.node_tree is None:
        return None
    edits = _Edits()
    edits.inputs = {k: v for k, v in _group_inputs(mat).items() if k in as_built and as_built[k] != v}
    edits.kept = {n.name for n in mat.node_tree.nodes if n.name not in built}
    for link in mat.node_tree.links:
        a, b = link.from_node.name, link.to_node.name
        if (a in edits.kept) != (b in edits.kept):  # one end is the user's, the other rebuilt
            edits.links.append((a, link.from_socket.identifier, link.from_socket.name,
                                b, link.to_socket.identifier, link.to_socket.name))
    return edits


def _socket(sockets: Any, identifier: str, name: str) -> Any | None:
    for s in sockets:
        if s.identifier == identifier:
            return s
    return sockets.get(name)


def _reapply(mat: Any, edits: _Edits | None) -> None:
    """Put the user's edits back on the rebuilt material (inputs and links that still exist)."""
    if edits is None:
        return
    tree = mat.node_tree
    node = tree.nodes.get("Source Phong")
    for name, value in edits.inputs.items():
        socket = node.inputs.get(name) if node is not None else None
        if socket is not None and not socket.is_linked:
            socket.default_value = value
    for a, a_id, a_name, b, b_id, b_name in edits.links:
        src, dst = tree.nodes.get(a), tree.nodes.get(b)
        if src is None or dst is None:
            continue
        out, inp = _socket(src.outputs, a_id, a_name), _socket(dst.inputs, b_id, b_name)
        if out is not None and inp is not None:
            tree.links.new(out, inp)


def _record_build(mat: Any, kept: set[str]) -> None:
    mat[BUILT_KEY] = json.dumps(sorted(n.name for n in mat.node_tree.nodes if n.name not in kept))
    mat[INPUTS_KEY] = json.dumps(_group_inputs(mat))


@contextmanager
def _building_into(target: Any | None, edits: _Edits | None) -> Iterator[None]:
    """Inside, the node compiler's ``new_material`` hands out ``target`` instead of a new
    datablock: a rebuild keeps the material itself, so every user, its name and other add-ons'
    properties stay. The nodes of the last build and their drivers are removed; with ``edits``
    the user's own nodes stay (``_reapply`` restores their links and the edited inputs)."""
    if target is None:
        yield
        return
    from .nodes import blender_lit
    from .nodes import material as material_mod
    from .nodes.graph import Graph

    def reuse(_name: str) -> tuple[Any, Graph]:
        if target.node_tree is None or bpy.app.version < (5, 0, 0):
            target.use_nodes = True  # deprecated in 5.0, where materials always have a node tree
        tree = target.node_tree
        kept = edits.kept if edits is not None else set()
        anim = tree.animation_data
        if anim is not None:  # drivers of the old light bindings and proxies
            for fc in list(anim.drivers):
                m = _NODE_PATH.match(fc.data_path)
                if m is None or m.group(1).replace('\\"', '"') not in kept:
                    anim.drivers.remove(fc)
        if kept:
            for node in [n for n in tree.nodes if n.name not in kept]:
                tree.nodes.remove(node)
        else:
            tree.nodes.clear()  # one call: removing node by node costs a tree update each
        for k in [k for k in target.keys() if k.startswith("source_phong_")]:
            del target[k]
        if hasattr(target, "surface_render_method"):
            target.surface_render_method = "DITHERED"  # Blender's default; the build sets BLENDED for alpha
        return target, Graph(tree)

    saved = material_mod.new_material, blender_lit.new_material
    material_mod.new_material = blender_lit.new_material = reuse
    try:
        yield
    finally:
        material_mod.new_material, blender_lit.new_material = saved


_TRANSACTION = ("materials", "node_groups", "images")  # what building a material creates


def _high_water() -> int:
    """The newest ``session_uid`` among what an import creates (IDs get increasing uids)."""
    import numpy as np

    mark = 0
    for name in _TRANSACTION:
        coll = getattr(bpy.data, name)
        if len(coll):
            buf = np.empty(len(coll), np.int64)
            coll.foreach_get("session_uid", buf)
            mark = max(mark, int(buf.max()))
    return mark


def _restore(target: Any, backup: Any) -> None:
    """A rebuild in place failed: ``backup`` (a copy taken before it) takes over ``target``'s
    users and name."""
    name = target.name
    target.user_remap(backup)
    bpy.data.materials.remove(target)
    backup.name = name


def _rollback(mark: int) -> None:
    """Remove every material, node group and image created after ``mark``."""
    doomed = [b for name in _TRANSACTION for b in getattr(bpy.data, name) if b.session_uid > mark]
    if doomed:
        bpy.data.batch_remove(doomed)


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
        try:
            for path in paths:
                queue.append((path, pool.submit(load, path, roots=roots, game=game, profile=profile)))
                if len(queue) > ahead:
                    yield queue.popleft()
            while queue:
                yield queue.popleft()
        finally:  # the caller stopped (an error, Ctrl-C): files not started are not loaded
            for _, future in queue:
                future.cancel()


# --- Shading a model's material slots from the game's files ----------------------------------


@dataclass
class ShadeEntry:
    """One material slot: what was found for it (``core.game_materials`` statuses) and done."""

    object: str
    slot: int
    material: str
    status: str  # "found", "not found", "ambiguous", "failed", "empty slot"
    path: str | None = None
    via: str = ""
    candidates: list[str] = field(default_factory=list)
    error: str = ""
    warnings: list[str] = field(default_factory=list)


def slot_cdmaterials(obj: Any, mat: Any, scene: Any = None) -> list[str]:
    """The ``$cdmaterials`` folders an importer recorded for ``obj``'s material ``mat``, in the
    engine's order: a ``cdmaterials`` / ``$cdmaterials`` custom property (a list, or a ``;``- or
    line-separated string) on the object, its mesh or its parent armature; Blender Source Tools'
    per-material ``vs.override_dmx_export_path`` and its scene-wide ``vs.material_path`` (the
    folder it records from a DMX/QC import)."""
    found: list[str] = []
    holders = [obj, getattr(obj, "data", None), getattr(obj, "parent", None)]
    for holder in holders:
        if holder is None:
            continue
        for prop in ("cdmaterials", "$cdmaterials"):
            value = holder.get(prop)
            if value is None:
                continue
            items = value.replace(";", "\n").splitlines() if isinstance(value, str) else list(value)
            found += [str(v).strip() for v in items if str(v).strip()]
    vs = getattr(mat, "vs", None)
    if vs is not None and getattr(vs, "override_dmx_export_path", "").strip():
        found.append(vs.override_dmx_export_path.strip())
    scene_vs = getattr(scene, "vs", None) if scene is not None else None
    if scene_vs is not None and getattr(scene_vs, "material_path", "").strip():
        found.append(scene_vs.material_path.strip())
    return list(dict.fromkeys(found))


def slot_material_name(mat: Any) -> str:
    """The name to look a slot's VMT up by: the engine path an importer recorded (ours, or
    SourceIO's ``full_path``), else the material's name."""
    for prop in ("source_phong_engine_path", "full_path"):
        value = mat.get(prop)
        if isinstance(value, str) and value.strip():
            return value.strip()
    return mat.name


def shade_objects(
    objects: Iterable[Any], finder: Any, *, context: Any = None, profile: str | None = None,
    mode: str | None = None, lights: Sequence[Any] | None = None,
) -> list[ShadeEntry]:
    """Rebuild every material slot of ``objects`` in place from the VMT ``finder``
    (``core.game_materials.MaterialFinder``) finds for it; a material used by several slots is
    rebuilt once. Returns one entry per slot (found / not found / ambiguous / failed)."""
    from ..core.errors import SourcePhongError
    from ..core.game_materials import FOUND, load_located
    from . import images

    context = context or bpy.context
    prefs = addon_preferences(context)
    profile = profile or (prefs.profile if prefs else "sdk2013-mp")
    scene = context.scene
    if lights is None:
        lights = scene_lights(scene) if scene is not None else []
    done: dict[int, ShadeEntry] = {}  # material pointer -> its result
    entries: list[ShadeEntry] = []
    with images.batch():
        for obj in objects:
            for i, slot in enumerate(getattr(obj, "material_slots", ())):
                mat = slot.material
                if mat is None:
                    entries.append(ShadeEntry(obj.name, i, "", "empty slot"))
                    continue
                prior = done.get(mat.as_pointer())
                if prior is not None:
                    entries.append(ShadeEntry(obj.name, i, mat.name, prior.status, prior.path, prior.via,
                                              prior.candidates, prior.error, prior.warnings))
                    continue
                match = finder.find(slot_material_name(mat), slot_cdmaterials(obj, mat, scene))
                entry = ShadeEntry(obj.name, i, mat.name, match.status, match.path, match.via,
                                   list(match.candidates))
                if match.status == FOUND:
                    try:
                        material, textures, warnings, key = load_located(finder.fs, match, profile,
                                                                         missing=missing_mode(context))
                        display = (Path(match.located.file) / match.path if match.located.archive
                                   else Path(match.located.file))
                        result = import_vmt(display, context=context, profile=profile, mode=mode, lights=lights,
                                            loaded=(material, textures, warnings), into=mat, key=key)
                        entry.warnings = list(result.warnings)
                        record_search(result.material, finder.fs, match.path)
                    except SourcePhongError as exc:
                        entry.status, entry.error = "failed", str(exc)
                done[mat.as_pointer()] = entry
                entries.append(entry)
    return entries


def shade_summary(entries: Sequence[ShadeEntry]) -> dict[str, int]:
    """Slots per status."""
    counts: dict[str, int] = {}
    for e in entries:
        counts[e.status] = counts.get(e.status, 0) + 1
    return counts


def search_roots(context: Any = None) -> list[Path]:
    """The preferences' game folders, as ``GameFileSystem`` roots: a folder holding a
    ``gameinfo.txt`` stands for all of its search paths (VPKs, ``custom/*``, the base game)."""
    prefs = addon_preferences(context)
    roots: list[Path] = []
    for raw in prefs.search_paths() if prefs else []:
        p = Path(raw)
        info = p / "gameinfo.txt"
        roots.append(info if p.is_dir() and info.is_file() else p)
    return roots


def game_filesystem(context: Any = None, game: str | Path | None = None) -> Any:
    """The game file system shading looks in: ``game`` (a folder with gameinfo.txt) when given,
    else the preferences' game folders."""
    from ..core.filesystem import GameFileSystem

    if game:
        return GameFileSystem(game=game)
    return GameFileSystem(search_roots(context))


def import_from_game(name: str, finder: Any, **kwargs: Any) -> ImportResult:
    """Import the VMT an engine path (``materials/models/x.vmt``, ``models/x``) or a unique
    basename names, found through ``finder``'s game file system (loose, custom/ or inside a VPK).
    Raises ``SourcePhongError`` when it is not found or ambiguous. ``kwargs`` go to ``import_vmt``."""
    from ..core.errors import SourcePhongError
    from ..core.game_materials import AMBIGUOUS, FOUND, load_located

    match = finder.find(name)
    if match.status == AMBIGUOUS:
        raise SourcePhongError(f"ambiguous: one of {', '.join(match.candidates)}", name)
    if match.status != FOUND:
        raise SourcePhongError(f"not found in the game's files (looked for {', '.join(match.tried) or name})", name)
    prefs = addon_preferences(kwargs.get("context"))
    profile = kwargs.pop("profile", None) or (prefs.profile if prefs else "sdk2013-mp")
    material, textures, warnings, key = load_located(finder.fs, match, profile,
                                                     missing=missing_mode(kwargs.get("context")))
    display = Path(match.located.file) / match.path if match.located.archive else Path(match.located.file)
    result = import_vmt(display, profile=profile, loaded=(material, textures, warnings), key=key, **kwargs)
    record_search(result.material, finder.fs, match.path)
    return result


SEARCH_KEY = "source_phong_search"  # JSON: the search paths a material was found through


def record_search(mat: Any, fs: Any, engine: str) -> None:
    """Remember where ``mat``'s VMT was found (its engine path and the file system's search
    paths, in order) so that a re-import finds it again without the preferences."""
    mat["source_phong_engine_path"] = engine
    mat[SEARCH_KEY] = json.dumps([m.label for m in fs.mounts])


def recorded_filesystem(mat: Any, context: Any = None) -> Any:
    """The file system ``mat`` was found through (``record_search``), else the preferences'."""
    from ..core.filesystem import GameFileSystem

    try:
        roots = json.loads(mat.get(SEARCH_KEY, ""))
    except (TypeError, ValueError):
        return game_filesystem(context)
    return GameFileSystem([r for r in roots if Path(r).exists()])
