"""``source-phong reference MATERIAL.vmt --scene SCENE.json --gbuffer G.exr --out REF.exr``.

Evaluates the analytic engine model (core/model.py) on a render's G-buffer with the camera,
lights and ambient cube of its scene file, and writes the result as a multi-layer EXR:
``Reference.RGBA`` plus one RGB layer per term (Diffuse, Specular, Rim, Envmap, SelfIllum) and
the shading normal used (``Normal.XYZ``). Formats: docs/formats.md. Python: :func:`reference`.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import cli

HELP = "evaluate the engine model on a G-buffer EXR with a scene file; write the reference EXR"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("material", help="the .vmt file")
    parser.add_argument("--scene", required=True, metavar="SCENE.json", help="scene description (docs/formats.md)")
    parser.add_argument("--gbuffer", metavar="G.exr",
                        help="multi-layer EXR with the G-buffer (default: the scene's gbuffer.file)")
    parser.add_argument("--out", required=True, metavar="REF.exr", help="the reference EXR to write")
    parser.add_argument("--root", action="append", default=[], metavar="DIR",
                        help="extra search root for textures and includes (repeatable; added to the scene's)")
    parser.add_argument("--profile", help="override the scene's profile")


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
    material: Any = None,
    textures: Mapping[str, Any] | None = None,
    envmap: Any = None,
) -> dict[str, Any]:
    """Write the model's reference EXR for a G-buffer and return a JSON-able summary.

    ``material`` (a SourceMaterial) and ``textures`` (role -> Texture) skip reading the VMT and
    its textures (core/resolve.py, core/textures.py), e.g. for materials built in code.
    """
    from ..core.filesystem import GameFileSystem
    from ..core.model import TERMS, evaluate
    from ..core.scene import read_gbuffer, read_scene, resolve_roots, write_reference

    t0 = time.perf_counter()
    scene = read_scene(scene_path)
    if gbuffer_path is None:
        if not scene.gbuffer_file:
            raise ValueError(f"{scene_path}: no --gbuffer given and the scene names no gbuffer.file")
        gbuffer_path = Path(scene_path).resolve().parent / scene.gbuffer_file
    search = [*resolve_roots(scene, scene_path), *(Path(r) for r in roots)]
    warnings: list[str] = []
    if material is None:
        from ..core.resolve import read_material

        material = read_material(material_path, roots=search, profile=profile or scene.profile)
    warnings.extend(material.warnings)
    if textures is None:
        from ..core.textures import load_textures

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


def run(args: argparse.Namespace) -> int:
    for name, value in (("material", args.material), ("--scene", args.scene)):
        if not Path(value).is_file():
            raise cli.UsageError(f"{name}: no such file: {value}")
    if args.gbuffer and not Path(args.gbuffer).is_file():
        raise cli.UsageError(f"--gbuffer: no such file: {args.gbuffer}")
    cli.vmt_argument(args.material)
    try:
        summary = reference(args.material, args.scene, args.gbuffer, args.out, roots=args.root, profile=args.profile)
    except (ValueError, RuntimeError, OSError) as exc:
        cli.emit(args, {"error": str(exc)}, f"source-phong reference: error: {exc}")
        return cli.EXIT_FAILED
    ref = summary["reference"]
    lines = [
        f"{summary['out']}: {summary['pixels']} px of {summary['resolution'][0]}x{summary['resolution'][1]}, "
        f"{summary['lights']} light(s), profile {summary['profile']}",
        f"  reference mean {ref['mean']}, max {ref['max']}",
        f"  evaluated in {summary['seconds']['evaluate']} s",
    ]
    if "beauty_vs_reference" in summary:
        b = summary["beauty_vs_reference"]
        lines.append(f"  beauty vs reference: max {b['max_abs']:.3g}, mean {b['mean_abs']:.3g} (linear)")
    lines += [f"  warning: {w}" for w in summary["warnings"]]
    cli.emit(args, summary, "\n".join(lines))
    return cli.EXIT_OK
