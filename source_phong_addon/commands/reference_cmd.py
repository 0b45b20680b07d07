"""``source-phong reference MATERIAL.vmt --scene SCENE.json --gbuffer G.exr --out REF.exr``.

Evaluates the analytic engine model (core/model.py) on a render's G-buffer with the camera,
lights and ambient cube of its scene file, and writes the result as a multi-layer EXR:
``Reference.RGBA`` plus one RGB layer per term (Diffuse, Specular, Rim, Envmap, SelfIllum) and
the shading normal used (``Normal.XYZ``). Formats: docs/formats.md. Python:
:func:`source_phong_addon.core.reference.reference`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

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


def run(args: argparse.Namespace) -> int:
    for name, value in (("material", args.material), ("--scene", args.scene)):
        if not Path(value).is_file():
            raise cli.UsageError(f"{name}: no such file: {value}")
    if args.gbuffer and not Path(args.gbuffer).is_file():
        raise cli.UsageError(f"--gbuffer: no such file: {args.gbuffer}")
    cli.vmt_argument(args.material)

    from ..core.reference import reference  # numpy and the model only when the command runs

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
