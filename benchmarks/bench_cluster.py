"""Batch import on Dask distributed: 1 local worker against 2 (issue target: 2 workers >= 1.6x one)
on a batch of >= 500 materials, the corpus copied under distinct paths.

    .venv-5.0/bin/python benchmarks/bench_cluster.py [--corpus DIR] [--copies 10] [--workers 1 2]

Runs the real ``source-phong import FOLDER --cluster local:N`` end to end for each N, side by side in
one run (cluster start, the shards as bpy subprocesses on the workers, the merge and save in the
client), and prints each time, the shard phase apart from the merge, and the speed-up over the first
N. The machine's core count bounds what N can show: on 2 cores, 2 workers and the client's merge
share them with everything else running.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_import import REPO, default_corpus, replicate


def import_on(folder: Path, workers: int, out: Path, asset_library: bool = False) -> dict:
    cmd = [sys.executable, "-m", "source_phong_addon", "import", str(folder), "--out", str(out), "--json",
           "--quiet", "--cluster", f"local:{workers}"]
    if asset_library:  # the parts kept beside the index, linked, not merged
        cmd += ["--parts-dir", str(out.parent / out.stem), "--asset-library"]
    t = time.perf_counter()
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    wall = time.perf_counter() - t
    if "{" not in run.stdout:
        raise SystemExit(f"import on local:{workers} failed:\n{run.stderr[-3000:]}")
    summary = json.loads(run.stdout[run.stdout.index("{"):])
    summary["wall"] = wall
    return summary


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corpus", type=Path, default=default_corpus())
    ap.add_argument("--copies", type=int, default=10, help="copies of the corpus (distinct paths)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--min-materials", type=int, default=500)
    ap.add_argument("--asset-library", action="store_true",
                    help="shards kept and linked into one index (--asset-library) instead of merged")
    args = ap.parse_args()
    print(f"corpus {args.corpus} x{args.copies}; {'asset library (index)' if args.asset_library else 'merged'}; "
          f"{os.cpu_count()} cores; load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())} before the run")
    with tempfile.TemporaryDirectory(prefix="bench_cluster_") as tmp:
        batch = replicate(args.corpus, args.copies, Path(tmp) / "batch")
        count = sum(1 for p in batch.rglob("*") if p.suffix.lower() == ".vmt")
        if count < args.min_materials:
            raise SystemExit(f"only {count} VMTs; raise --copies to reach {args.min_materials}")
        results = {}
        for n in args.workers:
            out = Path(tmp) / f"library_{n}" / "index.blend" if args.asset_library else Path(tmp) / f"library_{n}.blend"
            results[n] = import_on(batch, n, out, args.asset_library)
    base = results[args.workers[0]]
    for n, r in results.items():
        merge = r["seconds"] - r["shard_seconds"]
        print(f"local:{n}: {r['imported']}/{r['total']} materials in {r['seconds']:.1f} s "
              f"(shards {r['shard_seconds']:.1f} s over {r['shards']} shard(s), "
              f"{'index' if args.asset_library else 'merge + save'} {merge:.1f} s; "
              f"{r['wall']:.1f} s with process start), {r['materials_per_s']:.1f} materials/s, "
              f"speed-up {base['seconds'] / r['seconds']:.2f}x (shards alone "
              f"{base['shard_seconds'] / r['shard_seconds']:.2f}x)")
    if 2 in results and 1 in results:
        ratio = results[1]["seconds"] / results[2]["seconds"]
        print(f"2 workers vs 1: {ratio:.2f}x, target >= 1.6x: {'MET' if ratio >= 1.6 else 'MISSED'}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
