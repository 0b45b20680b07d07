"""Fidelity benchmark: the phong materials of the samples and of the corpus (when present),
rendered by the Source-exact group in Cycles and EEVEE and compared with the engine model on
each render's own G-buffer (the interpolated per-vertex frame, docs/formats.md §3).

    .venv-5.0/bin/python benchmarks/bench_fidelity.py [--engine cycles --engine eevee]
        [--resolution 48] [--limit N] [--corpus DIR] [--timeout S] [--json OUT.json]

Prints, per material and engine, the max and p99 error (8-bit sRGB levels, non-silhouette
pixels, the engine's opacity), the node count of its group (nodes of the group tree, nested
groups counted through) and, per engine, how many materials are within 2/255, 0.5/255 and
0.01/255. EEVEE shader compile times are benchmarks/bench_nodes.py's (one fresh process per
measurement; here a re-render of the same scene took as long as the first, so first minus
re-render measured nothing). Each engine runs in its own process under a timeout (EEVEE can
hang, blender_headless.md). The corpus is ``--corpus``, else SOURCE_PHONG_CORPUS or
../shared/corpus/vmt; without one only the samples are measured.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

BOUNDS = (2.0, 0.5, 0.01)


def phong_materials(corpus: Path | None) -> list[Path]:
    """Sample VMTs, then the corpus's VMTs that set $phong (the report command's choice)."""
    from source_phong_addon.commands.report_cmd import _phong_vmts

    paths = _phong_vmts(REPO / "sample_vmts")
    if corpus is not None:
        paths += _phong_vmts(corpus)
    return paths


def node_count(tree) -> int:
    """Nodes of a node tree, nested group nodes counted through (each use once)."""
    n = 0
    for node in tree.nodes:
        if node.bl_idname == "ShaderNodeGroup" and node.node_tree is not None:
            n += node_count(node.node_tree)
        else:
            n += 1
    return n


def worker(engine: str, resolution: int, paths: list[str]) -> None:
    """Render and compare each material; one JSON line per material on stdout."""
    import bpy

    from source_phong_addon.core.errors import SourcePhongError
    from source_phong_addon.core.ingest import load
    from source_phong_addon.harness.compare import compare_render
    from source_phong_addon.harness.render import render_material

    with tempfile.TemporaryDirectory() as tmp:
        for i, p in enumerate(paths):
            row: dict = {"material": p, "engine": engine}
            try:
                m, tex, _ = load(Path(p))
                if not m.phong:
                    row["skipped"] = "not the skin path (phong off)"
                    print("ROW " + json.dumps(row), flush=True)
                    continue
                t0 = time.perf_counter()
                result = render_material(m, tex, engine=engine, resolution=resolution, out=Path(tmp) / f"{i}.exr")
                row["render_s"] = time.perf_counter() - t0
                group = bpy.data.node_groups.get(result.node_group)
                row["group"] = result.node_group
                row["nodes"] = node_count(group) if group is not None else None
                metrics = compare_render(m, tex, result.exr, result.json)
                row.update(pixels=metrics.pixels, max=metrics.max_all, p99=max(metrics.p99))
            except (SourcePhongError, OSError) as exc:  # a bad corpus file is a row with its error
                row["error"] = f"{type(exc).__name__}: {exc}"
            print("ROW " + json.dumps(row), flush=True)


def run_engine(engine: str, resolution: int, paths: list[Path], timeout: float) -> list[dict]:
    cmd = [sys.executable, __file__, "--worker", engine, "--resolution", str(resolution), "--", *map(str, paths)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=REPO)
        out = proc.stdout
    except subprocess.TimeoutExpired as exc:
        out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        print(f"{engine}: timed out after {timeout:.0f} s; the materials rendered so far are listed")
    return [json.loads(line[4:]) for line in out.splitlines() if line.startswith("ROW ")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engine", action="append", choices=("cycles", "eevee"))
    ap.add_argument("--resolution", type=int, default=48)
    ap.add_argument("--limit", type=int, default=None, help="at most this many materials")
    ap.add_argument("--corpus", type=Path, default=None)
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per engine")
    ap.add_argument("--json", type=Path, default=None, help="write every row here")
    ap.add_argument("--worker", choices=("cycles", "eevee"), help=argparse.SUPPRESS)
    ap.add_argument("paths", nargs="*", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker, args.resolution, args.paths)
        return

    from source_phong_addon.harness.corpus import corpus_root

    corpus = args.corpus or corpus_root()
    paths = phong_materials(corpus)[: args.limit]
    print(f"{len(paths)} phong materials (samples{' + corpus ' + str(corpus) if corpus else '; no corpus'}), "
          f"{args.resolution}px sphere, 1 sample; errors in 8-bit sRGB levels vs the model")
    rows = []
    for engine in args.engine or ("cycles", "eevee"):
        got = run_engine(engine, args.resolution, paths, args.timeout)
        rows += got
        print(f"\n== {engine} ==")
        print(f"{'material':60s} {'max':>8s} {'p99':>8s} {'px':>5s} {'nodes':>6s}")
        measured = []
        for r in got:
            name = str(Path(r["material"]).relative_to(REPO) if r["material"].startswith(str(REPO))
                       else Path(r["material"]).relative_to(corpus) if corpus else r["material"])[-60:]
            if "error" in r or "skipped" in r:
                print(f"{name:60s} {r.get('error') or r['skipped']}")
                continue
            if not r["pixels"]:
                print(f"{name:60s} {'no pixels compared':>23s} {r['nodes']!s:>6s}")
                continue
            print(f"{name:60s} {r['max']:8.3f} {r['p99']:8.3f} {r['pixels']:5d} {r['nodes']!s:>6s}")
            measured.append(r)
        counts = ", ".join(f"{sum(r['max'] <= b for r in measured)} within {b:g}/255" for b in BOUNDS)
        print(f"{engine}: {len(measured)} compared: {counts}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
