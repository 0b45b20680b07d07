"""The engine model on a render's G-buffer: the reference image every render is compared with.

:func:`reference` reads a scene file (camera, lights, ambient cube; docs/formats.md §1) and the
G-buffer EXR it names, evaluates core/model.py on it and writes the multi-layer reference EXR
(``Reference.RGBA``, one RGB layer per term, ``Normal.XYZ``; docs/formats.md). Used by the
``reference`` command and by harness/compare.py.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import SourcePhongError
from .filesystem import GameFileSystem
from .model import TERMS, evaluate
from .params import SourceMaterial
from .sampler import EnvCube
from .scene import read_gbuffer, read_scene, resolve_roots, write_reference
from .texture import Texture


def _stats(values: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
    sel = values[mask]
    if sel.size == 0:
        return {"min": None, "max": None, "mean": None}
    return {"min": sel.min(axis=0).tolist(), "max": sel.max(axis=0).tolist(), "mean": sel.mean(axis=0).tolist()}


def reference(
    material_path: str | Path,
    scene_path: str | Path,
    gbuffer_path: str | Path | None,
    out_path: str | Path,
    *,
    roots: Sequence[str | Path] = (),
    profile: str | None = None,
    material: SourceMaterial | None = None,
    textures: Mapping[str, Texture] | None = None,
    envmap: EnvCube | None = None,
) -> dict[str, Any]:
    """Write the model's reference EXR for a G-buffer and return a JSON-able summary.

    ``gbuffer_path`` None: the scene's ``gbuffer.file``. ``material`` (a SourceMaterial) and
    ``textures`` (role -> Texture) skip reading the VMT and its textures (core/resolve.py,
    core/textures.py), e.g. for materials built in code. Raises ValueError for a scene or
    G-buffer the model cannot use.
    """
    t0 = time.perf_counter()
    scene = read_scene(scene_path)
    if gbuffer_path is None:
        if not scene.gbuffer_file:
            raise SourcePhongError(f"{scene_path}: no --gbuffer given and the scene names no gbuffer.file")
        gbuffer_path = Path(scene_path).resolve().parent / scene.gbuffer_file
    search = [*resolve_roots(scene, scene_path), *(Path(r) for r in roots)]
    warnings: list[str] = []
    if material is None:
        from .resolve import read_material

        material = read_material(material_path, roots=search, profile=profile or scene.profile)
    warnings.extend(material.warnings)
    if textures is None:
        from .textures import load_textures

        textures, tex_warnings = load_textures(material, GameFileSystem.for_vmt(material_path, roots=search))
        warnings.extend(tex_warnings)
    gbuffer, beauty = read_gbuffer(gbuffer_path, scene.gbuffer)
    t1 = time.perf_counter()
    result = evaluate(material, textures, gbuffer, scene.camera.position, list(scene.lights), scene.ambient_cube,
                      envmap=envmap, terms=True)
    t2 = time.perf_counter()
    warnings.extend(result.warnings)
    write_reference(out_path, result)
    covered = result.coverage
    assert covered is not None and result.terms is not None
    summary: dict[str, Any] = {
        "material": str(material_path),
        "scene": str(scene_path),
        "gbuffer": str(gbuffer_path),
        "out": str(out_path),
        "profile": material.profile,
        "resolution": list(gbuffer.shape[::-1]),
        "pixels": int(covered.sum()),
        "lights": len(scene.lights),
        "reference": _stats(result.rgb, covered),
        "alpha": _stats(result.alpha[..., None], covered),
        "terms": {name: _stats(result.terms[name], covered) for name in TERMS},
        "seconds": {"read": round(t1 - t0, 4), "evaluate": round(t2 - t1, 4)},
        "warnings": list(dict.fromkeys(warnings)),
    }
    if beauty is not None and covered.any():
        diff = np.abs(beauty[..., :3] - result.rgb)[covered]
        summary["beauty_vs_reference"] = {"max_abs": float(diff.max()), "mean_abs": float(diff.mean()),
                                          "note": "linear, covered pixels, silhouettes included"}
    return summary
