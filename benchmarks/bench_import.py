"""Batch import of the whole corpus into a .blend: total time, materials/s, texture Mpixel/s, and
where the time goes (target: <= 3 s for 135 VMTs / 141 VTFs on 2 cores); then real texture sizes
and growth with the batch.

    .venv-5.0/bin/python benchmarks/bench_import.py [--corpus DIR] [--jobs N] [--large N] [--copies 10]

Runs the real `source-phong import` end to end (subprocess, save included; there the next files
are read and decoded on a background thread and the PNGs encoded on a pool while the nodes are
built) and then the same pipeline phase by phase in this process, one after the other: read +
resolve, texture decode (each file once), node building + images (PNG encoding runs beside it),
the wait for the last PNGs, packing + save. For scale, SourceIO took 260-300 ms per VertexLitGeneric
material on this machine when it was measured once (not re-measured here); the ratio printed uses 260 ms.

Real texture sizes (``--large N``, default 4; 0 skips; ``--large-dir`` keeps them): N generated
materials, each with its own 2048 x 2048 base (DXT1, or DXT5 with an alpha mask on every other
one), bump (DXT5, Phong mask in alpha) and exponent (DXT1), full mip chains, written with vtfpp
from procedural content that looks like a game's (multi-octave value noise: mottled albedo with
seams and grime, a height field's normals, an exponent map that follows it). End to end in a
subprocess and phase by phase (decode, node building + images, pack + save), target <= 60 ms per
material; and the interactive import of one of them: the operator call until the material is
usable (built and assigned).

Growth (``--copies C``, default 10; 0 skips): the corpus and C copies of it under distinct paths,
end to end each: the time ratio (target <= 1.05 C, i.e. linear) and peak memory (the import
process's max RSS, from wait4) per material.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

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
SOURCEIO_MS_PER_MATERIAL = 260.0  # SourceIO's median per material, from that one measurement (not here)


def end_to_end(corpus: Path, jobs: int, out: Path) -> dict:
    """One ``source-phong import`` process: its JSON summary, the wall time with process start, and
    its peak resident memory (``max_rss_mb``, from wait4's rusage of that one child)."""
    import os

    cmd = [sys.executable, "-m", "source_phong_addon", "import", str(corpus), "--out", str(out),
           "--json", "--quiet", "--jobs", str(jobs)]
    t = time.perf_counter()
    with tempfile.TemporaryFile("w+") as stdout:
        proc = subprocess.Popen(cmd, stdout=stdout, stderr=subprocess.DEVNULL, text=True, cwd=REPO)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - t
        stdout.seek(0)
        text = stdout.read()
    if "{" not in text:
        raise SystemExit(f"import of {corpus} failed (exit {proc.returncode})")
    summary = json.loads(text[text.index("{"):])
    summary["wall_with_process_start"] = wall
    summary["max_rss_mb"] = usage.ru_maxrss / 1024.0  # kilobytes on Linux
    return summary


def phases(corpus: Path) -> dict[str, float]:
    """The import pipeline one phase after the other, in this process (the command overlaps them)."""
    import bpy

    from source_phong_addon.blender import images
    from source_phong_addon.blender.importer import record
    from source_phong_addon.blender.nodes.material import build_material
    from source_phong_addon.commands.import_cmd import _store_images
    from source_phong_addon.core.errors import SourcePhongError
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
        except (SourcePhongError, OSError):  # the corpus has deliberately broken files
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


# --- real texture sizes: a generated 2048^2 set ---------------------------------------------------


def value_noise(size: int, rng, octaves: int = 7, base_cells: int = 4) -> np.ndarray:
    """Tileable multi-octave value noise in 0..1 (each octave a random lattice, bilinearly upsampled)."""
    out = np.zeros((size, size))
    amp, total = 1.0, 0.0
    for o in range(octaves):
        cells = base_cells << o
        if cells > size:
            break
        lattice = rng.random((cells, cells))
        t = (np.arange(size) + 0.5) * cells / size - 0.5
        i0 = np.floor(t).astype(int)
        f = t - i0
        f = f * f * (3 - 2 * f)  # smoothstep: no lattice creases
        i0 %= cells
        i1 = (i0 + 1) % cells
        rows = lattice[i0] * (1 - f)[:, None] + lattice[i1] * f[:, None]  # (size, cells)
        out += amp * (rows[:, i0] * (1 - f)[None, :] + rows[:, i1] * f[None, :])
        total += amp
        amp *= 0.55
    return out / total


def large_textures(size: int, seed: int) -> dict[str, np.ndarray]:
    """RGBA8 base, bump and exponent images that look like a worn painted-metal / skin texture."""
    rng = np.random.default_rng(seed)
    broad, fine, grime = value_noise(size, rng, 5), value_noise(size, rng, 9, 16), value_noise(size, rng, 6, 8)
    hue = rng.random(3) * 0.5 + 0.25
    seams = (np.abs(np.sin(np.linspace(0, 6 * np.pi, size)))[None, :] < 0.02) | \
        (np.abs(np.sin(np.linspace(0, 4 * np.pi, size)))[:, None] < 0.02)
    albedo = hue[None, None] * (0.6 + 0.5 * broad[..., None]) * (0.85 + 0.3 * fine[..., None])
    albedo *= (1.0 - 0.6 * np.clip(grime - 0.55, 0, 1)[..., None] * 2.0)
    albedo[seams] *= 0.35
    alpha = np.where(grime > 0.35, 1.0, 0.0)  # a cut-out / tint mask with hard edges
    height = 0.7 * broad + 0.3 * fine - 0.4 * seams
    dx = (np.roll(height, -1, 1) - np.roll(height, 1, 1)) * size / 2.0
    dy = (np.roll(height, -1, 0) - np.roll(height, 1, 0)) * size / 2.0
    n = np.stack([-dx * 0.004, -dy * 0.004, np.ones_like(height)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    mask = np.clip(0.3 + 0.7 * (1 - grime), 0, 1)
    expo = np.clip(0.1 + 0.5 * fine * (1 - grime), 0, 1)

    def u8(a):
        return np.clip(np.round(a * 255.0), 0, 255).astype(np.uint8)

    base = np.concatenate([u8(np.clip(albedo, 0, 1)), u8(alpha)[..., None]], -1)
    bump = np.concatenate([np.clip(np.round(127.0 + 128.0 * n), 0, 255).astype(np.uint8), u8(mask)[..., None]], -1)
    exponent = np.stack([u8(expo), u8(0.2 * fine), np.zeros_like(u8(expo)), np.full_like(u8(expo), 255)], -1)
    return {"base": base, "bump": bump, "exponent": exponent}


def write_dxt(path: Path, rgba: np.ndarray, dxt5: bool, normal: bool = False) -> None:
    from sourcepp import vtfpp

    opts = vtfpp.VTF.CreationOptions()
    opts.version = 2
    opts.output_format = vtfpp.ImageFormat.DXT5 if dxt5 else vtfpp.ImageFormat.DXT1
    opts.compute_mips = True
    opts.compute_thumbnail = True
    opts.compute_reflectivity = True
    h, w = rgba.shape[:2]
    vtf = vtfpp.VTF.create(np.ascontiguousarray(rgba).tobytes(), vtfpp.ImageFormat.RGBA8888, w, h, opts)
    if normal:
        vtf.flags = vtf.flags | 0x80  # TEXTUREFLAGS_NORMAL
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(vtf.bake())


LARGE_VMT = """VertexLitGeneric
{{
	$basetexture models/large/{name}_base
	$bumpmap models/large/{name}_normal
	$phong 1
	$phongexponenttexture models/large/{name}_exponent
	$phongboost 4
	$phongfresnelranges "[0.1 0.5 1]"
{extra}}}
"""


def make_large_set(into: Path, count: int, size: int = 2048) -> Path:
    """``count`` materials under ``into``/materials/models/large, each with its own 2048^2 DXT set."""
    folder = into / "materials" / "models" / "large"
    for i in range(count):
        name = f"large_{i:02d}"
        tex = large_textures(size, seed=1000 + i)
        dxt5_base = i % 2 == 1
        write_dxt(folder / f"{name}_base.vtf", tex["base"], dxt5=dxt5_base)
        write_dxt(folder / f"{name}_normal.vtf", tex["bump"], dxt5=True, normal=True)
        write_dxt(folder / f"{name}_exponent.vtf", tex["exponent"], dxt5=False)
        extra = "\t$basemapalphaphongmask 0\n\t$alphatest 1\n" if dxt5_base else ""
        (folder / f"{name}.vmt").write_text(LARGE_VMT.format(name=name, extra=extra))
    return into


INTERACTIVE = """
import sys, time, bpy
sys.path.insert(0, {repo!r})
from source_phong_addon import register
bpy.ops.wm.read_factory_settings(use_empty=True)
register()
bpy.ops.mesh.primitive_uv_sphere_add()
t = time.perf_counter()
result = bpy.ops.import_scene.source_phong_vmt(filepath={vmt!r}, assign=True)
seconds = time.perf_counter() - t
ob = bpy.context.active_object
mat = ob.active_material
usable = result == {{"FINISHED"}} and mat is not None and mat.node_tree is not None
print("INTERACTIVE", seconds, usable)
"""


def interactive(vmt: Path) -> tuple[float, bool]:
    """The operator call in a fresh Blender (add-on registered, a mesh selected) until it returns
    with the material built and assigned: what an artist waits for after the file dialog."""
    code = INTERACTIVE.format(repo=str(REPO), vmt=str(vmt))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=600)
    line = [ln for ln in run.stdout.splitlines() if ln.startswith("INTERACTIVE ")]
    if not line:
        raise SystemExit(f"interactive import failed:\n{run.stderr[-2000:]}")
    _, seconds, usable = line[0].split()
    return float(seconds), usable == "True"


def report_phases(ph: dict[str, float]) -> None:
    keys = ("read_resolve", "decode_textures", "build_nodes_images", "png_wait", "pack_save")
    total = sum(ph[k] for k in keys)
    for key in keys:
        print(f"  {key:<20} {ph[key]:6.3f} s  {100 * ph[key] / total:5.1f} %  "
              f"({1000 * ph[key] / max(ph['materials'], 1):.1f} ms/material)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corpus", type=Path, default=default_corpus())
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3, help="end-to-end runs; the median is judged")
    ap.add_argument("--large", type=int, default=4, help="generated 2048^2 DXT materials (0: skip)")
    ap.add_argument("--large-dir", type=Path, default=None,
                    help="keep the generated 2048^2 set here and reuse it when it is already there")
    ap.add_argument("--copies", type=int, default=10, help="corpus copies for the growth check (0: skip)")
    args = ap.parse_args()
    runs = []
    for _ in range(max(1, args.repeat)):
        with tempfile.TemporaryDirectory() as tmp:
            runs.append(end_to_end(args.corpus, args.jobs, Path(tmp) / "library.blend"))
    runs.sort(key=lambda r: r["seconds"])
    e2e = runs[len(runs) // 2]
    print("end-to-end runs: " + ", ".join(f"{r['seconds']:.2f} s" for r in runs) + " (median judged)")
    ph = phases(args.corpus)
    per_mat_ms = 1000.0 * e2e["seconds"] / max(e2e["imported"], 1)
    print(f"end to end: {e2e['imported']}/{e2e['total']} materials in {e2e['seconds']:.2f} s "
          f"({e2e['materials_per_s']:.1f} materials/s; {e2e['wall_with_process_start']:.2f} s with process start), "
          f"target <= 3 s: {'MET' if e2e['seconds'] <= 3.0 else 'MISSED'}")
    print(f"per material: {per_mat_ms:.1f} ms; vs SourceIO's quoted {SOURCEIO_MS_PER_MATERIAL:.0f} ms: "
          f"{SOURCEIO_MS_PER_MATERIAL / per_mat_ms:.1f}x faster (target >= 10x)")
    print(f"textures: {ph['texture_mpixels']:.2f} Mpixel decoded once, "
          f"{ph['texture_mpixels'] / ph['decode_textures']:.1f} Mpixel/s")
    print("where the time goes (in-process, warm interpreter):")
    report_phases(ph)
    if args.large > 0:
        with tempfile.TemporaryDirectory(prefix="bench_large_") as tmp:
            root = args.large_dir or Path(tmp) / "large"
            have = sorted(root.rglob("*.vmt")) if root.is_dir() else []
            if len(have) != args.large:
                t = time.perf_counter()
                make_large_set(root, args.large)
                print(f"2048^2 set: {args.large} materials x 3 DXT1/DXT5 textures with mips, generated in "
                      f"{time.perf_counter() - t:.1f} s")
            else:
                print(f"2048^2 set: {args.large} materials reused from {root}")
            big = end_to_end(root, args.jobs, Path(tmp) / "large.blend")
            ms = 1000.0 * big["seconds"] / max(big["imported"], 1)
            print(f"  end to end: {big['imported']}/{big['total']} in {big['seconds']:.2f} s, {ms:.0f} ms per material "
                  f"(target <= 60 ms: {'MET' if ms <= 60 else 'MISSED'}); peak RSS {big['max_rss_mb']:.0f} MB")
            lph = phases(root)
            print(f"  phases ({lph['texture_mpixels']:.1f} Mpixel, "
                  f"{lph['texture_mpixels'] / lph['decode_textures']:.1f} Mpixel/s decode):")
            report_phases(lph)
            vmt = sorted(root.rglob("*.vmt"))[0]
            seconds, usable = interactive(vmt)
            print(f"  interactive: operator call to a usable material, {vmt.name}: {seconds * 1000:.0f} ms "
                  f"({'usable' if usable else 'NOT usable'})")
    if args.copies > 0:
        with tempfile.TemporaryDirectory(prefix="bench_growth_") as tmp:
            batch = replicate(args.corpus, args.copies, Path(tmp) / "batch")
            one = end_to_end(args.corpus, args.jobs, Path(tmp) / "one.blend")
            many = end_to_end(batch, args.jobs, Path(tmp) / "many.blend")
        ratio = many["seconds"] / one["seconds"]
        n_ratio = many["imported"] / max(one["imported"], 1)
        print(f"growth: {one['imported']} -> {many['imported']} materials ({n_ratio:.1f}x): {one['seconds']:.2f} s -> "
              f"{many['seconds']:.2f} s, {ratio:.2f}x (target <= {1.05 * n_ratio:.1f}x: "
              f"{'MET' if ratio <= 1.05 * n_ratio else 'MISSED'}); peak RSS {one['max_rss_mb']:.0f} -> "
              f"{many['max_rss_mb']:.0f} MB ({one['max_rss_mb'] / max(one['imported'], 1):.2f} -> "
              f"{many['max_rss_mb'] / max(many['imported'], 1):.2f} MB per material)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
