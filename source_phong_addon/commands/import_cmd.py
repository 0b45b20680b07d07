"""``source-phong import PATHS... --out library.blend``: batch import into a .blend library."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .. import cluster
from ..cli import EXIT_FAILED, EXIT_OK, UsageError, emit

HELP = "import VMT files or whole folders into a .blend library (materials, shared node groups, images)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("paths", nargs="+", type=Path, help="VMT files or folders (searched recursively)")
    p.add_argument("--out", type=Path, required=True, help="the .blend file to write")
    p.add_argument("--root", action="append", default=[], type=Path, help="extra game/material root (repeatable)")
    p.add_argument("--game", type=Path, help="a game folder with gameinfo.txt")
    p.add_argument("--profile", default="sdk2013-mp")
    p.add_argument("--textures", choices=("pack", "save"), default="pack",
                   help="pack images into the .blend, or save them as PNG/EXR beside it")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (each imports a shard)")
    p.add_argument("--shard", default="1/1", help="K/N: import only the K-th of N equal shares (1-based)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    cluster.add_arguments(p)


def parse_shard(text: str) -> tuple[int, int]:
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise UsageError(f"--shard expects K/N (e.g. 2/4), got {text!r}") from None
    if not (n >= 1 and 1 <= k <= n):
        raise UsageError(f"--shard {text}: need 1 <= K <= N")
    return k, n


def collect(paths: list[Path]) -> list[Path]:
    found: list[Path] = []
    for p in paths:
        if p.is_dir():
            found += sorted(q for q in p.rglob("*") if q.suffix.lower() == ".vmt" and q.is_file())
        elif p.is_file():
            found.append(p)
        else:
            raise UsageError(f"{p}: no such file or folder")
    return found


def shard_of(files: list[Path], k: int, n: int) -> list[Path]:
    """Round-robin shares: stable for a given file list, so a farm's shards never overlap."""
    return [f for i, f in enumerate(files) if i % n == k - 1]


def progress(i: int, total: int, name: str, quiet: bool) -> None:
    if quiet or total == 0:
        return
    if not sys.stderr.isatty():  # a log file gets a line per tenth, not a stream of \r
        if i == total or (i * 10 // total) != ((i - 1) * 10 // total):
            sys.stderr.write(f"[{i}/{total}] {name}\n")
        return
    width = 30
    done = int(width * i / total)
    sys.stderr.write(f"\r[{'#' * done}{'.' * (width - done)}] {i}/{total} {name[:40]:<40}")
    if i == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    k, n = parse_shard(args.shard)
    if args.jobs < 1:
        raise UsageError("--jobs must be >= 1")
    files = shard_of(collect(args.paths), k, n)
    if cluster.requested(args):
        summary = cluster.run_import(args, files)
    elif args.jobs > 1 and len(files) > 1:
        summary = _run_parallel(args, files)
    else:
        summary = import_files(files, args)
    text = [f"imported {summary['imported']} of {summary['total']} material(s) into {args.out}",
            f"{summary['warnings']} warning(s), {len(summary['failed'])} failed",
            f"{summary['seconds']:.2f} s ({summary['materials_per_s']:.1f} materials/s)"]
    text += [f"  FAILED {f['path']}: {f['error']}" for f in summary["failed"]]
    emit(args, summary, "\n".join(text))
    return EXIT_OK if not summary["failed"] else EXIT_FAILED


def import_files(files: list[Path], args: argparse.Namespace) -> dict:
    import bpy

    from ..blender import images
    from ..blender.importer import import_vmt, prefetch

    t0 = time.perf_counter()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    failed, warnings, imported = [], 0, 0
    # The next files are read and decoded, and PNGs encoded, on other cores while the nodes are built.
    ahead = prefetch(files, roots=args.root, game=args.game, profile=args.profile)
    with images.batch():
        for i, (path, loading) in enumerate(ahead):
            progress(i, len(files), path.name, args.quiet)
            try:
                result = import_vmt(path, roots=args.root, game=args.game, profile=args.profile, lights=[],
                                    loaded=loading.result())
            except Exception as exc:  # a batch goes on past a bad file and lists it at the end
                failed.append({"path": str(path), "error": f"{type(exc).__name__}: {exc}"})
                continue
            result.material.use_fake_user = True  # a library keeps materials nobody uses yet
            imported += 1
            warnings += len(result.warnings)
    progress(len(files), len(files), "", args.quiet)
    _store_images(args.out, args.textures)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(args.out.resolve()), compress=False)
    seconds = time.perf_counter() - t0
    return {"out": str(args.out), "total": len(files), "imported": imported, "warnings": warnings,
            "failed": failed, "seconds": seconds, "materials_per_s": imported / seconds if seconds else 0.0}


def _store_images(out: Path, how: str) -> None:
    """Pack every image, or save each beside ``out``: the packed PNGs (blender.images) as they
    are, float images as OpenEXR."""
    import bpy

    folder = out.parent / f"{out.stem}_textures"
    for image in bpy.data.images:
        if image.type not in {"IMAGE", "UV_TEST"}:
            continue  # leave render results and viewers alone
        if how == "pack":
            if image.packed_file is None:
                image.pack()
            continue
        folder.mkdir(parents=True, exist_ok=True)
        name = bpy.path.clean_name(image.name)
        if image.packed_file is not None and image.source == "FILE":  # a packed PNG (blender.images)
            target = folder / (name + ".png")
            target.write_bytes(image.packed_file.data)
            image.unpack(method="REMOVE")
        else:
            is_float = image.is_float
            image.file_format = "OPEN_EXR" if is_float else "PNG"
            target = folder / (name + (".exr" if is_float else ".png"))
            image.filepath_raw = str(target)
            image.save()
        image.filepath = bpy.path.relpath(str(target), start=str(out.parent.resolve()))


def _run_parallel(args: argparse.Namespace, files: list[Path]) -> dict:
    """Each worker imports one shard into its own .blend; the parent appends and de-duplicates."""
    import json

    t0 = time.perf_counter()
    jobs = min(args.jobs, len(files))
    with tempfile.TemporaryDirectory() as tmp:
        procs = []
        for j in range(jobs):
            part = Path(tmp) / f"part{j}.blend"
            cmd = shard_command(args, files, j + 1, jobs, part)
            procs.append((part, subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=dict(os.environ))))
        parts = []
        for part, proc in procs:
            out, _ = proc.communicate()
            parts.append((part, json.loads(out[out.index("{"):]) if "{" in out else None))
        return merge_parts(args, files, parts, t0)


def shard_command(args: argparse.Namespace, files: list[Path], k: int, n: int, part: Path) -> list[str]:
    """The command line that imports shard ``k``/``n`` of ``files`` into ``part`` (a JSON summary on stdout)."""
    cmd = [sys.executable, "-m", __package__.rsplit(".", 1)[0], "import", *map(str, files),
           "--out", str(part), "--shard", f"{k}/{n}", "--profile", args.profile,
           "--textures", "pack", "--json", "--quiet"]
    for r in args.root:
        cmd += ["--root", str(r)]
    if args.game:
        cmd += ["--game", str(args.game)]
    return cmd


def merge_parts(args: argparse.Namespace, files: list[Path], parts: list[tuple[Path, dict | None]],
                t0: float) -> dict:
    """Append the materials of each shard's .blend (``parts``: path and its JSON summary, None for a
    worker that failed), map shared groups and images back onto one, save ``args.out``."""
    import bpy

    # The first part is opened, not appended: Blender's append slows with every datablock Main
    # already holds, so the largest share of the work is the one that costs nothing.
    present = [part for part, _ in parts if part.exists()]
    if present:
        bpy.ops.wm.open_mainfile(filepath=str(present[0].resolve()))
    else:
        bpy.ops.wm.read_factory_settings(use_empty=True)
    for part in present[1:]:
        with bpy.data.libraries.load(str(part), link=False) as (src, dst):
            dst.materials = list(src.materials)
    _merge_duplicates()
    for mat in bpy.data.materials:
        mat.use_fake_user = True
    _store_images(args.out, args.textures)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    # _store_images wrote the paths relative to --out already; the open file is the first part
    bpy.ops.wm.save_as_mainfile(filepath=str(args.out.resolve()), compress=False, relative_remap=False)
    return summarise_parts(args.out, files, parts, t0)


def summarise_parts(out: Path, files: list[Path], parts: list[tuple[Path, dict | None]], t0: float) -> dict:
    """The shards' JSON summaries as one, for the batch of ``files`` begun at ``t0``."""
    seconds = time.perf_counter() - t0
    summaries = [s for _, s in parts if s]
    failed = [f for s in summaries for f in s["failed"]]
    failed += [{"path": str(p), "error": "worker failed"} for p, s in parts if s is None]
    imported = sum(s["imported"] for s in summaries)
    return {"out": str(out), "total": len(files), "imported": imported,
            "warnings": sum(s["warnings"] for s in summaries), "failed": failed, "seconds": seconds,
            "materials_per_s": imported / seconds if seconds else 0.0}


def _merge_duplicates() -> None:
    """Appending shards duplicates the datablocks they share: map each copy back onto one.

    Images are the same image when their key is (source file, colour space, size:
    blender.images.image_key), whatever their names (two textures may share a name); node groups when
    their names are, 'Name.001' being the appended copy of 'Name' (a group is named by what it
    computes). The copies' users are the materials' and groups' nodes: those are re-pointed in one
    pass and the copies removed together (ID.user_remap per copy scans all of Main each time)."""
    import bpy

    from ..blender.images import KEY

    remap: dict = {}
    first: dict = {}
    for image in bpy.data.images:
        key = image.get(KEY)
        if key is not None and first.setdefault(key, image) != image:
            remap[image] = first[key]
    by_name = {group.name: group for group in bpy.data.node_groups}
    for group in bpy.data.node_groups:
        stem, _, suffix = group.name.rpartition(".")
        if stem and suffix.isdigit() and len(suffix) == 3 and stem in by_name:
            remap[group] = by_name[stem]
    if not remap:
        return
    trees = [mat.node_tree for mat in bpy.data.materials if mat.node_tree] + list(bpy.data.node_groups)
    for tree in trees:
        for node in tree.nodes:
            image = getattr(node, "image", None)
            if image is not None and image in remap:
                node.image = remap[image]
            if node.bl_idname == "ShaderNodeGroup" and node.node_tree is not None and node.node_tree in remap:
                node.node_tree = remap[node.node_tree]
    for block, keep in remap.items():
        if block.users > int(block.use_fake_user):  # a user the pass above does not know
            block.user_remap(keep)
    bpy.data.batch_remove(list(remap))
