"""An 8-bit cubemap VTF imported into a .blend: peak memory and .blend size per byte of input.

    .venv-5.0/bin/python benchmarks/bench_cube_atlas.py [--side 720] [--json]

The VTF (RGBA8888, six side x side faces and vtfpp's seventh, the sphere map, no mips: 14.5 MB
at the default 720) is written with vtfpp from a sky-like picture (a smooth gradient per face
plus a little noise, so the PNG neither collapses nor stays raw). A VertexLitGeneric VMT names
it as its $envmap, and each mode imports it in a fresh bpy child (``importer.import_vmt``, as
the operator does) and saves the .blend uncompressed:

- ``bytes``: the shipped path (``images.cube_atlas``): the atlas is a byte image, packed as the
  PNG of its texels;
- ``float32``: the same with ``images.is_8bit`` answering False, i.e. the float32 atlas packed
  as 32-bit OpenEXR that every cube used to get.

Printed: the child's peak RSS (``VmHWM``) minus its peak before the import (bpy and the add-on
loaded), and the .blend's size, each per byte of the VTF and as a multiple of the decoded
8-bit texels (6 x side^2 x 4 bytes). Noisy on a shared machine (the time especially).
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

import numpy as np

REPO = Path(__file__).resolve().parents[1]
PYTHON = REPO / ".venv-5.0" / "bin" / "python"

CHILD = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
mode, vmt, out = sys.argv[2], sys.argv[3], sys.argv[4]
import bpy
from source_phong_addon.blender import images
from source_phong_addon.blender.importer import import_vmt


def peak():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
    return 0


bpy.ops.wm.read_factory_settings(use_empty=True)
if mode == "float32":
    images.is_8bit = lambda texture: False
before = peak()
t = time.perf_counter()
import_vmt(vmt, lights=[])
atlas = [im for im in bpy.data.images if im.name.startswith("cube ")][0]
bpy.ops.wm.save_as_mainfile(filepath=out, compress=False)
seconds = time.perf_counter() - t
print("RESULT", peak() - before, seconds, int(atlas.is_float), atlas.packed_file.size)
"""


def make_cube_vtf(side: int) -> bytes:
    """A side x side RGBA8888 cubemap (no mips, no thumbnail) written by vtfpp."""
    from sourcepp import vtfpp

    opts = vtfpp.VTF.CreationOptions()
    opts.output_format = vtfpp.ImageFormat.RGBA8888
    opts.is_cubemap = True
    opts.compute_mips = False
    opts.compute_thumbnail = False
    opts.compute_reflectivity = False
    opts.width_resize_method = opts.height_resize_method = vtfpp.ImageConversion.ResizeMethod.NONE
    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:side, 0:side] / max(side - 1, 1)
    faces = []
    for f in range(6):
        rgb = np.stack([0.3 + 0.5 * y, 0.4 + 0.3 * x * y, 0.9 - 0.4 * y + 0.05 * f], -1) * 255.0
        rgb += rng.normal(0.0, 3.0, rgb.shape)
        px = np.concatenate([rgb, np.full((side, side, 1), 255.0)], -1)
        faces.append(np.clip(np.rint(px), 0, 255).astype(np.uint8))
    tex = vtfpp.VTF.create(faces[0].tobytes(), vtfpp.ImageFormat.RGBA8888, side, side, opts)
    for f in range(1, 6):
        tex.set_image(faces[f].tobytes(), vtfpp.ImageFormat.RGBA8888, side, side,
                      vtfpp.ImageConversion.ResizeFilter.DEFAULT, 0, 0, f)
    return bytes(tex.bake())


def run(mode: str, vmt: Path, out: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    t = time.perf_counter()
    res = subprocess.run([str(PYTHON), "-c", CHILD, str(REPO), mode, str(vmt), str(out)],
                         capture_output=True, text=True, env=env, timeout=600)
    line = next((ln for ln in res.stdout.splitlines() if ln.startswith("RESULT")), None)
    if line is None:
        raise RuntimeError(f"{mode}: child failed\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
    _, rss, seconds, is_float, packed = line.split()
    return {"mode": mode, "rss": int(rss), "seconds": float(seconds), "float": bool(int(is_float)),
            "packed": int(packed), "blend": out.stat().st_size, "wall": time.perf_counter() - t}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side", type=int, default=720)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        root = Path(d) / "materials"
        (root / "bench").mkdir(parents=True)
        data = make_cube_vtf(args.side)
        (root / "bench" / "sky.vtf").write_bytes(data)
        vmt = root / "bench" / "cube.vmt"
        vmt.write_text('"VertexLitGeneric"\n{\n\t"$envmap" "bench/sky"\n}\n')
        texels = 6 * args.side * args.side * 4
        rows = [run(mode, vmt, Path(d) / f"{mode}.blend") for mode in ("bytes", "float32")]
    for r in rows:
        r.update(vtf=len(data), texels8=texels)
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(f"8-bit cubemap VTF: {args.side}x{args.side} x 6 faces, {len(data) / 1e6:.1f} MB; "
          f"8-bit texels {texels / 1e6:.1f} MB (noisy, shared machine)")
    for r in rows:
        print(f"  {r['mode']:8s} atlas {'float' if r['float'] else 'byte '}  RSS +{r['rss'] / 1e6:7.1f} MB "
              f"({r['rss'] / len(data):5.2f} B/B of input)  .blend {r['blend'] / 1e6:7.1f} MB "
              f"({r['blend'] / len(data):5.2f} B/B; packed atlas {r['packed'] / 1e6:6.1f} MB)  "
              f"{r['seconds']:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
