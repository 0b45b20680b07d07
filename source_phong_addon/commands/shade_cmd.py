"""``source-phong shade SCENE.blend --game DIR --out OUT.blend``: re-shade a model's material slots
from the game's files (``blender.importer.shade_objects``), in place, and save the result."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from .. import cli

HELP = "rebuild every material slot of a .blend from its VMT in the game's files (found by the slot's name)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="the .blend holding the model (its slots named after their VMTs)")
    p.add_argument("--game", help="a game folder with gameinfo.txt (its search paths, VPKs and custom/)")
    p.add_argument("--root", action="append", default=[], help="extra game folder, materials folder or VPK "
                   "searched before --game (repeatable)")
    p.add_argument("--out", required=True, help="the .blend to write (may be the scene itself)")
    p.add_argument("--object", action="append", default=[], help="only these objects (repeatable; default all)")
    p.add_argument("--profile", default="sdk2013-mp")
    p.add_argument("--strict", action="store_true", help="exit 1 when any slot is not found or ambiguous")


def run(args: argparse.Namespace) -> int:
    from ..core.errors import SourcePhongError
    from ..core.filesystem import GameFileSystem
    from ..core.game_materials import FOUND, MaterialFinder

    scene = Path(args.scene)
    if not str(args.scene).strip() or not scene.is_file():
        raise cli.UsageError(f"{args.scene}: no such .blend file")
    if not args.game and not args.root:
        raise cli.UsageError("give --game DIR (a folder with gameinfo.txt) or --root")
    try:
        fs = GameFileSystem(roots=args.root, game=args.game)
    except (SourcePhongError, OSError, ValueError) as exc:
        raise cli.UsageError(str(exc)) from None

    import bpy

    from ..blender.importer import shade_objects, shade_summary

    t0 = time.perf_counter()
    bpy.ops.wm.open_mainfile(filepath=str(scene.resolve()))
    objects = [o for o in bpy.data.objects if getattr(o, "material_slots", None)]
    if args.object:
        missing = sorted(set(args.object) - {o.name for o in objects})
        if missing:
            raise cli.UsageError(f"no object(s) with material slots named {', '.join(missing)}")
        objects = [o for o in objects if o.name in args.object]
    entries = shade_objects(objects, MaterialFinder(fs), profile=args.profile)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(out.resolve()), compress=False)
    counts = shade_summary(entries)
    slots = [e.__dict__ for e in entries]
    summary = {"scene": str(scene), "out": str(out), "search_paths": fs.search_paths, "counts": counts,
               "slots": slots, "seconds": time.perf_counter() - t0}
    lines = [f"{e.object} slot {e.slot + 1} {e.material!r}: {e.status}"
             + (f" {e.path} ({e.via})" if e.path else "")
             + (f" one of {', '.join(e.candidates)}" if e.candidates else "")
             + (f": {e.error}" if e.error else "") for e in entries]
    lines.append(f"shaded {counts.get(FOUND, 0)} of {len(entries)} slot(s) into {out}: "
                 + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
    cli.emit(args, summary, "\n".join(lines))
    if counts.get("failed"):
        return cli.EXIT_FAILED
    if args.strict and counts.get(FOUND, 0) + counts.get("empty slot", 0) < len(entries):
        return cli.EXIT_FAILED
    return cli.EXIT_OK
