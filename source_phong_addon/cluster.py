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


def requested(args: argparse.Namespace) -> bool:
    return bool(getattr(args, "scheduler", None) or getattr(args, "cluster", None))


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
            "seconds": time.perf_counter() - t0, "host": os.uname().nodename}


def run_import(args: argparse.Namespace, files: list[Path]) -> dict:
    """``source-phong import`` with ``--scheduler``/``--cluster``: the shards on Dask, the merge here."""
    from .commands.import_cmd import merge_parts

    if getattr(args, "jobs", 1) != 1:
        raise UsageError("--jobs runs local processes; with --scheduler/--cluster the workers are Dask's")
    if args.shards is not None and args.shards < 1:
        raise UsageError("--shards must be >= 1")
    t0 = time.perf_counter()
    with contextlib.ExitStack() as stack:
        send_back = args.parts_dir is None and not getattr(args, "cluster", None)
        folder = args.parts_dir or Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="source_phong_")))
        with client_for(args) as client:
            threads = sum(client.nthreads().values()) or 1
            parts = run_shards(client, args, files, folder.resolve(), send_back)
        summary = merge_parts(args, files, parts, t0)  # the workers are gone: the merge has the cores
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
    named = [p.absolute() for p in (args.paths if args.shard == "1/1" else files)]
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
