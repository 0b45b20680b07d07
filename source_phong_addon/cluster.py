"""Batch commands on Dask distributed: ``--scheduler ADDRESS`` or ``--cluster local:N``.

The unit of work is the one a farm manager already runs: a shard, ``source-phong import FILES
--shard K/N --out part_K.blend`` as its own process (one bpy per process, Blender's data is
global to it). Each Dask task runs one shard command as a subprocess on a worker and hands back
its JSON summary (and, when the client cannot see the worker's disk, the part's bytes); the client
merges the parts exactly as ``--jobs`` does (commands/import_cmd.merge_parts). Dask schedules,
retries a shard whose worker died, and spreads the shards over machines; nothing here is a queue.

Workers should run one thread each (``dask worker ADDRESS --nthreads 1 --nworkers K``): a task
is a whole bpy process, so a second thread would only run a second Blender beside it.

Dask is the optional ``cluster`` extra of the command line (pyproject), never a dependency of the
extension: this module imports no bpy and imports dask only when a cluster is asked for.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .cli import UsageError

INSTALL_HINT = "pip install 'source-phong[cluster]' (dask[distributed])"


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("Dask distributed (the 'cluster' extra)")
    where = g.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the shards on this Dask scheduler (e.g. tcp://head:8786)")
    where.add_argument("--cluster", metavar="local:N",
                       help="start a local Dask cluster of N single-threaded worker processes")
    g.add_argument("--shards", type=int, default=None,
                   help="shards to cut the batch into (default: one per worker thread)")
    g.add_argument("--parts-dir", type=Path, default=None,
                   help="a folder the workers and this client share, for the shards' .blend files "
                        "(default: a temporary folder with local:N; with --scheduler the workers send "
                        "the files back through Dask)")
    g.add_argument("--asset-library", action="store_true",
                   help="keep the shards' .blend files in --parts-dir as an asset library (materials marked "
                        "as assets) and write --out as a file linking them, instead of merging")


def requested(args: argparse.Namespace) -> bool:
    """Whether to run on Dask; the Dask-only options without --scheduler/--cluster are a usage error."""
    on_dask = bool(getattr(args, "scheduler", None) or getattr(args, "cluster", None))
    if not on_dask:
        given = [flag for flag, value in (("--shards", getattr(args, "shards", None)),
                                          ("--parts-dir", getattr(args, "parts_dir", None)),
                                          ("--asset-library", getattr(args, "asset_library", False))) if value]
        if given:
            raise UsageError(f"{', '.join(given)} need --scheduler or --cluster")
    return on_dask


def parse_local(text: str) -> int:
    """``local:N`` -> N (worker processes)."""
    kind, _, count = text.partition(":")
    if kind != "local" or not count.isdigit() or int(count) < 1:
        raise UsageError(f"--cluster expects local:N with N >= 1 (e.g. local:4), got {text!r}")
    return int(count)


@contextlib.contextmanager
def client_for(args: argparse.Namespace) -> Iterator[Any]:
    """A dask.distributed Client on ``--scheduler``, or on a LocalCluster of ``--cluster local:N``
    single-threaded worker processes, closed (and the cluster stopped) on exit."""
    workers = parse_local(args.cluster) if getattr(args, "cluster", None) else None
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise UsageError(f"--scheduler/--cluster need Dask: {INSTALL_HINT} ({exc})") from None
    if workers is None:
        with Client(args.scheduler, timeout="30s") as client:
            yield client
        return
    import logging

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as local, Client(local) as client:
        yield client


def run_shard(cmd: list[str], part: str, send_back: bool) -> dict:
    """The Dask task: run one shard command with this worker's interpreter and report back.

    Runs on the worker, so ``sys.executable`` is the worker's Python (with bpy and this package),
    not the client's. Returns the shard's JSON summary (None when the process failed), the tail of
    its stderr, and the part file's bytes when ``send_back`` (the client cannot see this disk).
    """
    import json

    cmd = [sys.executable, *cmd[1:]]
    if send_back:
        tmp = tempfile.mkdtemp(prefix="source_phong_shard_")
        local = Path(tmp) / Path(part).name
        cmd[cmd.index("--out") + 1] = str(local)
    else:
        local = Path(part)
        local.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ))
    out = proc.stdout
    summary = json.loads(out[out.index("{"):]) if proc.returncode in (0, 1) and "{" in out else None
    data = None
    if send_back:
        if local.exists():
            data = local.read_bytes()
        import shutil

        shutil.rmtree(local.parent, ignore_errors=True)
    return {"summary": summary, "returncode": proc.returncode, "stderr": proc.stderr[-2000:], "data": data,
            "seconds": time.perf_counter() - t0, "host": socket.gethostname()}


def run_import(args: argparse.Namespace, files: list[Path]) -> dict:
    """``source-phong import`` with ``--scheduler``/``--cluster``: the shards on Dask, the merge here."""
    from .commands.import_cmd import merge_parts, summarise_parts

    if getattr(args, "jobs", 1) != 1:
        raise UsageError("--jobs runs local processes; with --scheduler/--cluster the workers are Dask's")
    if args.shards is not None and args.shards < 1:
        raise UsageError("--shards must be >= 1")
    if args.asset_library and args.parts_dir is None:
        raise UsageError("--asset-library keeps the shards' files: give --parts-dir")
    t0 = time.perf_counter()
    with contextlib.ExitStack() as stack:
        send_back = args.parts_dir is None and not getattr(args, "cluster", None)
        folder = args.parts_dir or Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="source_phong_")))
        with client_for(args) as client:
            threads = sum(client.nthreads().values()) or 1
            parts = run_shards(client, args, files, folder.resolve(), send_back)
        shard_seconds = time.perf_counter() - t0
        if args.asset_library:
            index = index_parts([p for p, _ in parts if p.exists()], args.out)
            summary = summarise_parts(args.out, files, parts, t0)  # its seconds include the index
            summary["index"] = index
        else:
            summary = merge_parts(args, files, parts, t0)  # the workers are gone: the merge has the cores
    summary["shard_seconds"] = shard_seconds  # cluster start + every shard; the rest is the merge
    summary["shards"] = len(parts)
    summary["workers"] = threads
    return summary


def run_shards(client: Any, args: argparse.Namespace, files: list[Path], folder: Path,
               send_back: bool) -> list[tuple[Path, dict | None]]:
    """Submit one task per shard and wait for all; returns (part path, summary or None) in shard order."""
    from dask.distributed import as_completed

    from .commands.import_cmd import progress, shard_command

    threads = sum(client.nthreads().values()) or 1
    n = max(1, min(args.shards or threads, len(files)))
    # A worker's working folder is not ours: absolute paths. The whole batch is named by its folders
    # when it can be (a game's 10^5 file names would overflow a command line); each shard then
    # lists them itself, in the same sorted order (import_cmd.collect).
    named = [Path(p).absolute() for p in (args.paths if args.shard == "1/1" else files)]
    token = uuid.uuid4().hex[:8]
    futures = {}
    for k in range(1, n + 1):
        part = folder / f"part_{k}_of_{n}.blend"
        cmd = shard_command(args, named, k, n, part)
        future = client.submit(run_shard, cmd, str(part), send_back, key=f"import-shard-{k}-of-{n}-{token}",
                               pure=False, retries=1)
        futures[future] = (k, part)
    parts = []
    for done, (future, result) in enumerate(as_completed(futures, with_results=True), start=1):
        k, part = futures[future]
        if result["data"] is not None:
            part.write_bytes(result["data"])
        if result["summary"] is None:
            sys.stderr.write(f"shard {k}/{n} failed on {result['host']} (exit {result['returncode']}):\n"
                             f"{result['stderr']}\n")
        progress(done, n, f"shard {k}/{n} ({result['seconds']:.1f} s on {result['host']})", args.quiet)
        parts.append((k, part, result["summary"]))
    parts.sort(key=lambda p: p[0])  # merged in shard order, whoever finished first
    return [(part, summary) for _, part, summary in parts]


# --- the parts a farm leaves: one merged library, or an asset library of the parts -----------------

# One catalog for every imported material, the same in every part and index (uuid5 of a fixed name).
CATALOG_ID = str(uuid.uuid5(uuid.NAMESPACE_URL, "source-phong:catalog:materials"))
CATALOG_PATH = "Source Phong/Materials"


def read_part_summaries(parts: list[Path]) -> list[tuple[Path, dict | None]]:
    """Each part with the JSON summary its shard printed (``part_K.json`` beside ``part_K.blend``,
    what a farm task redirects ``--json`` into), None where there is none or it is unreadable."""
    import json

    out = []
    for part in parts:
        summary_file = part.with_suffix(".json")
        try:
            text = summary_file.read_text()
            summary = json.loads(text[text.index("{"):])
        except (OSError, ValueError):
            summary = None
        out.append((part, summary if part.exists() else None))
    return out


def merge_files(parts: list[Path], out: Path, textures: str = "pack") -> dict:
    """Merge shard libraries into ``out`` with the import command's own merge (``--jobs``)."""
    from .commands.import_cmd import merge_parts

    t0 = time.perf_counter()
    pairs = read_part_summaries(parts)
    summary = merge_parts(argparse.Namespace(out=out, textures=textures), [], pairs, t0)
    summary["total"] = sum(s["total"] for _, s in pairs if s) + sum(1 for _, s in pairs if s is None)
    return summary


def index_parts(parts: list[Path], out: Path) -> dict:
    """An asset library of the shard libraries, without merging them: every imported material in each
    part is marked as an asset in the catalog ``Source Phong/Materials`` (each part saved in place),
    the folder of ``out`` gets the catalog file, and ``out`` links every material of every part (relative
    paths), so one file opens the whole batch and the Asset Browser, pointed at the folder, lists it."""
    import bpy

    t0 = time.perf_counter()
    out = out.resolve()
    count = 0
    prefs = bpy.context.preferences.filepaths
    versions, prefs.save_version = prefs.save_version, 0  # no part_K.blend1 backups in the library
    for part in parts:
        bpy.ops.wm.open_mainfile(filepath=str(part.resolve()))
        for mat in bpy.data.materials:
            if "source_phong_vmt" not in mat:
                continue
            if mat.asset_data is None:
                mat.asset_mark()
            mat.asset_data.catalog_id = CATALOG_ID
            mat.asset_data.description = f"Source engine material {mat['source_phong_vmt']}"
            mat.asset_data.tags.new("Source Phong", skip_if_exists=True)
            count += 1
        bpy.ops.wm.save_mainfile(compress=False)
    prefs.save_version = versions
    out.parent.mkdir(parents=True, exist_ok=True)
    cats = out.parent / "blender_assets.cats.txt"
    if not cats.exists():
        cats.write_text(f"VERSION 1\n\n{CATALOG_ID}:{CATALOG_PATH}:{CATALOG_PATH.replace('/', '-')}\n")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    for part in parts:
        with bpy.data.libraries.load(str(part.resolve()), link=True, relative=True) as (src, dst):
            dst.materials = list(src.materials)
    # A linked datablock is written only while something uses it (a fake user does not count for
    # linked data): the scene holds one ID property per material.
    bpy.context.scene["source_phong_index"] = {mat.name: mat for mat in bpy.data.materials}
    bpy.ops.wm.save_as_mainfile(filepath=str(out), compress=False, relative_remap=True)
    return {"out": str(out), "parts": [str(p) for p in parts], "materials": count,
            "seconds": time.perf_counter() - t0}


def main(argv: list[str] | None = None) -> int:
    """``python -m source_phong_addon.cluster merge|index --out FILE PART.blend...``: the last step of a
    farm job whose tasks each ran ``source-phong import ... --shard K/N --out part_K.blend``."""
    import json

    ap = argparse.ArgumentParser(prog="python -m source_phong_addon.cluster", description=main.__doc__)
    sub = ap.add_subparsers(dest="step", required=True)
    merge = sub.add_parser("merge", help="append every part into one library (as --jobs does)")
    merge.add_argument("--textures", choices=("pack", "save"), default="pack")
    index = sub.add_parser("index", help="mark the parts' materials as assets and write a file linking them")
    for p in (merge, index):
        p.add_argument("--out", type=Path, required=True)
        p.add_argument("parts", nargs="+", type=Path)
    args = ap.parse_args(argv)
    missing = [str(p) for p in args.parts if not p.is_file()]
    if args.step == "index" and missing:
        ap.exit(2, f"no such part: {', '.join(missing)}\n")
    if args.step == "merge":
        summary = merge_files(args.parts, args.out, args.textures)
    else:
        summary = index_parts(args.parts, args.out)
    json.dump(summary, sys.stdout, indent=2, default=str)
    sys.stdout.write("\n")
    return 0 if not summary.get("failed") else 1


if __name__ == "__main__":  # pragma: no cover
    from .cli import exit_process

    exit_process(main())
