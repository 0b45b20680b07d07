"""``source-phong render MATERIAL.vmt|FOLDER``: headless render on a canonical scene.

One VMT: writes OUT.exr (the G-buffer: beauty, position, UV, coverage and the interpolated
per-vertex frame — vertex normal, tangent, binormal sign — under
Blender's channel names) and OUT.json (the scene file of docs/formats.md, naming those channels),
so ``source-phong reference MATERIAL.vmt --scene OUT.json --gbuffer OUT.exr --out REF.exr`` can
evaluate the model on the same samples (harness/render.py). A FOLDER: renders every .vmt under it
into OUT/ (EXR + JSON + the model's REF.exr each), writes OUT/contact_sheet.png (row-major tiles,
no labels) and prints one line per material with its tile position and its error against the
model (max / RMSE / p99 in 8-bit sRGB levels on non-silhouette pixels); exit 1 if any is over.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import cli
from ..core.errors import SourcePhongError

HELP = "render a material (or every .vmt in a folder) headless on a canonical scene"


def add_arguments(parser: argparse.ArgumentParser, *, folder: bool = True) -> None:
    from ..harness.scenes import SCENES

    parser.add_argument("path", help="a .vmt file" + (" or a folder of them" if folder else ""))
    parser.add_argument("--scene", default="sphere", choices=SCENES, help="canonical scene (default sphere)")
    parser.add_argument("--engine", default="cycles", choices=("cycles", "eevee"))
    parser.add_argument("--mode", default="source", choices=("source", "blender"),
                        help="source: the node group evaluates the engine's lighting (Source-exact); "
                        "blender: Blender BSDFs fitted to the engine's lobe (Blender-lit, approximate)")
    parser.add_argument("--samples", type=int, default=1, help="samples per pixel (1 = pixel centres)")
    parser.add_argument("--resolution", type=int, default=64, help="square image size in pixels")
    parser.add_argument("--out", default=None, help="OUT.exr (a folder for a folder input)")
    parser.add_argument("--root", action="append", default=[], metavar="DIR", help="extra search root")
    parser.add_argument("--game", metavar="DIR", help="a game folder with gameinfo.txt")
    parser.add_argument("--profile", default="sdk2013-mp", help="engine profile (default sdk2013-mp)")
    parser.add_argument("--uber", action="store_true", help="use the full (unspecialised) group")


def check(args: argparse.Namespace) -> None:
    if args.samples < 1:
        raise cli.UsageError("--samples must be >= 1")
    if not 4 <= args.resolution <= 4096:
        raise cli.UsageError("--resolution must be between 4 and 4096")
    if not Path(args.path).exists():
        raise cli.UsageError(f"no such file or folder: {args.path}")
    if not Path(args.path).is_dir():
        cli.vmt_argument(args.path)


def render_one(args: argparse.Namespace, vmt: Path, out: Path, compare: bool) -> dict:
    from ..core.filesystem import check_vmt_file
    from ..core.ingest import load
    from ..harness.compare import compare_render
    from ..harness.render import render_material

    check_vmt_file(vmt)  # as the importer: a readme or a VTF is refused, never rendered best-effort
    material, textures, warnings = load(vmt, roots=args.root, game=args.game, profile=args.profile)
    result = render_material(material, textures, scene_name=args.scene, engine=args.engine,
                             samples=args.samples, resolution=args.resolution, out=out, uber=args.uber,
                             mode=args.mode)
    entry = {"material": str(vmt), "exr": str(result.exr), "json": str(result.json),
             "node_group": result.node_group, "seconds": result.seconds, "warnings": warnings}
    if compare:
        ref = out.with_name(out.stem + ".ref.exr")
        metrics = compare_render(material, textures, result.exr, result.json, ref)
        entry["reference"] = str(ref)
        entry["metrics"] = metrics.as_dict()
        # The 2/255 bound is Source-exact's promise; Blender-lit is measured, not bounded.
        entry["passes"] = metrics.passes() if args.mode == "source" else True
    entry["_beauty"] = result.layers["beauty"]
    return entry


def run(args: argparse.Namespace) -> int:
    check(args)
    path = Path(args.path)
    if path.is_file():
        out = Path(args.out or path.with_suffix(".exr").name)
        try:
            entry = render_one(args, path, out, compare=False)
        except (SourcePhongError, OSError) as exc:
            cli.emit(args, {"material": str(path), "error": str(exc)}, f"{path}: {exc}")
            return cli.EXIT_FAILED
        entry.pop("_beauty")
        cli.emit(args, entry, f"{path}: wrote {entry['exr']} and {entry['json']} ({entry['node_group']})")
        return cli.EXIT_OK
    return run_folder(args, path)


def run_folder(args: argparse.Namespace, folder: Path) -> int:
    from ..harness.contact_sheet import COLUMNS, contact_sheet, tile

    out = Path(args.out or "out/render")
    vmts = sorted(folder.rglob("*.vmt"))
    if not vmts:
        raise cli.UsageError(f"{folder}: no .vmt files")
    columns = min(COLUMNS, len(vmts))
    entries, failed, tiles, labels, lines = [], [], [], [], []
    for vmt in vmts:
        rel = vmt.relative_to(folder).with_suffix("")
        target = out / (str(rel).replace("/", "__") + ".exr")
        try:
            entry = render_one(args, vmt, target, compare=True)
        except (SourcePhongError, OSError) as exc:  # a bad file is listed; a bug stops the batch
            failed.append({"material": str(vmt), "error": f"{type(exc).__name__}: {exc}"})
            lines.append(f"FAILED {rel}: {exc}")
            continue
        row, col = divmod(len(tiles), columns)  # labels need matplotlib: say where each tile is too
        tiles.append(tile(entry.pop("_beauty")))
        entry["tile"] = [row, col]
        m = entry["metrics"]
        labels.append(f"{rel.name}\nmax {m['max_all']:.3g}  RMSE {max(m['rmse']):.3g} (levels)")
        verdict = ("ok  " if entry["passes"] else "OVER") if args.mode == "source" else "    "
        numbers = (f" max {m['max_all']:6.3f}/255  rmse {max(m['rmse']):.3f}  p99 {max(m['p99']):.3f}"
                   f"  ({m['pixels']} px)") if m["pixels"] else "  no pixels compared"
        lines.append(f"{verdict} tile {len(tiles)} (row {row}, col {col})  {str(rel):44s}{numbers}")
        entries.append(entry)
    sheet = str(contact_sheet(tiles, out / "contact_sheet.png", columns=columns, labels=labels)) if tiles else None
    ok = not failed and all(e["passes"] for e in entries)
    payload = {"engine": args.engine, "mode": args.mode, "scene": args.scene, "contact_sheet": sheet,
               "columns": columns, "materials": entries, "failed": failed, "passes": ok}
    summary = (f"{sum(e['passes'] for e in entries)}/{len(vmts)} materials within {BOUND_TEXT} "
               f"({args.engine}, {args.scene}, {args.resolution}px)")
    if args.mode == "blender":
        summary = (f"{len(entries)}/{len(vmts)} materials rendered Blender-lit ({args.engine}, {args.scene}, "
                   f"{args.resolution}px): errors against the model measured, no bound (docs/blender_lit.md)")
    text = "\n".join(lines + [summary] + ([f"contact sheet: {sheet} ({columns} columns, row-major)"] if sheet else []))
    cli.emit(args, payload, text)
    return cli.EXIT_OK if ok else cli.EXIT_FAILED


BOUND_TEXT = "2/255 (sRGB 8-bit, non-silhouette pixels)"
