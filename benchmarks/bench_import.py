"""Batch import of the whole corpus into a .blend: total time, materials/s, texture Mpixel/s, and
where the time goes (issue 7: <= 3 s for 135 VMTs / 141 VTFs on 2 cores).

    .venv-5.0/bin/python benchmarks/bench_import.py [--corpus DIR] [--jobs N]

Runs the real `source-phong import` end to end (subprocess, save included; there the next files
are read and decoded on a background thread and the PNGs encoded on a pool while the nodes are
built) and then the same pipeline phase by phase in this process, one after the other: read +
resolve, texture decode (each file once), node building + images (PNG encoding runs beside it),
the wait for the last PNGs, packing + save. For scale, the issue quotes SourceIO at 260-300 ms per
VertexLitGeneric material on this machine (not re-measured here); the ratio printed uses 260 ms.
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
SAMPLES = REPO / "sample_vmts"


def default_corpus() -> Path:
    """The shared corpus beside the checkout, else the repo's sample materials."""
    corpus = REPO.parent / "shared" / "corpus" / "vmt"
    return corpus if corpus.is_dir() else SAMPLES


def replicate(corpus: Path, copies: int, into: Path) -> Path:
    """``copies`` copies of ``corpus`` under distinct paths (into/copy_00/..., each with its own
    materials root, so no material or texture is shared between copies): VMTs copied, everything
    else hard-linked where the file system allows (same bytes, distinct paths)."""
    import os
    import shutil

    for i in range(copies):
        dest = into / f"copy_{i:02d}"
        for src in corpus.rglob("*"):
            target = dest / src.relative_to(corpus)
            if src.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            if src.suffix.lower() == ".vmt":
                shutil.copyfile(src, target)
                continue
            try:
                os.link(src, target)
            except OSError:
                shutil.copyfile(src, target)
    return into
SOURCEIO_MS_PER_MATERIAL = 260.0  # quoted in issue 7 (median, measured there, not here)


def end_to_end(corpus: Path, jobs: int, out: Path) -> dict:
    cmd = [sys.executable, "-m", "source_phong_addon", "import", str(corpus), "--out", str(out),
           "--json", "--quiet", "--jobs", str(jobs)]
    t = time.perf_counter()
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    wall = time.perf_counter() - t
    summary = json.loads(run.stdout[run.stdout.index("{"):])
    summary["wall_with_process_start"] = wall
    return summary


def phases(corpus: Path) -> dict[str, float]:
    import bpy

    from source_phong_addon.blender import images
    from source_phong_addon.blender.importer import record
    from source_phong_addon.blender.nodes.material import build_material
    from source_phong_addon.commands.import_cmd import _store_images
    from source_phong_addon.core.filesystem import GameFileSystem
    from source_phong_addon.core.resolve import read_material
    from source_phong_addon.core.textures import load_textures

    files = sorted(p for p in corpus.rglob("*") if p.suffix.lower() == ".vmt")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    t0 = time.perf_counter()
    mats = []
    for p in files:
        fs = GameFileSystem.for_vmt(p)
        try:
            mats.append((p, fs, read_material(p, fs=fs)))
        except Exception:
            pass
    t1 = time.perf_counter()
    loaded = [(p, m, load_textures(m, fs)[0]) for p, fs, m in mats]
    t2 = time.perf_counter()
    texels = {id(t.pixels): t.pixels[0].shape[0] * t.pixels[0].shape[1] * t.pixels.shape[0]
              for _, _, tex in loaded for t in tex.values() if not t.stand_in}
    with images.batch():  # as the import command: PNGs encoded on the pool beside node building
        for p, m, tex in loaded:
            mat = build_material(m, tex, lights=[], name=p.stem)
            record(mat, p, m, m.warnings)
        t3 = time.perf_counter()
    t4 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        _store_images(Path(tmp) / "x.blend", "pack")
        bpy.ops.wm.save_as_mainfile(filepath=f"{tmp}/x.blend", compress=False)
    t5 = time.perf_counter()
    return {"materials": len(loaded), "read_resolve": t1 - t0, "decode_textures": t2 - t1,
            "build_nodes_images": t3 - t2, "png_wait": t4 - t3, "pack_save": t5 - t4,
            "texture_mpixels": sum(texels.values()) / 1e6}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corpus", type=Path, default=REPO.parent / "shared" / "corpus" / "vmt")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3, help="end-to-end runs; the median is judged")
    args = ap.parse_args()
    runs = []
    for _ in range(max(1, args.repeat)):
        with tempfile.TemporaryDirectory() as tmp:
            runs.append(end_to_end(args.corpus, args.jobs, Path(tmp) / "library.blend"))
    runs.sort(key=lambda r: r["seconds"])
    e2e = runs[len(runs) // 2]
    print("end-to-end runs: " + ", ".join(f"{r['seconds']:.2f} s" for r in runs) + " (median judged)")
    ph = phases(args.corpus)
    keys = ("read_resolve", "decode_textures", "build_nodes_images", "png_wait", "pack_save")
    total = sum(ph[k] for k in keys)
    per_mat_ms = 1000.0 * e2e["seconds"] / max(e2e["imported"], 1)
    print(f"end to end: {e2e['imported']}/{e2e['total']} materials in {e2e['seconds']:.2f} s "
          f"({e2e['materials_per_s']:.1f} materials/s; {e2e['wall_with_process_start']:.2f} s with process start), "
          f"target <= 3 s: {'MET' if e2e['seconds'] <= 3.0 else 'MISSED'}")
    print(f"per material: {per_mat_ms:.1f} ms; vs SourceIO's quoted {SOURCEIO_MS_PER_MATERIAL:.0f} ms: "
          f"{SOURCEIO_MS_PER_MATERIAL / per_mat_ms:.1f}x faster (target >= 10x)")
    print(f"textures: {ph['texture_mpixels']:.2f} Mpixel decoded once, "
          f"{ph['texture_mpixels'] / ph['decode_textures']:.1f} Mpixel/s")
    print("where the time goes (in-process, warm interpreter):")
    for key in keys:
        print(f"  {key:<20} {ph[key]:6.3f} s  {100 * ph[key] / total:5.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
