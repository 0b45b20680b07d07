"""Hostile input: peak memory and time per input size, for the inputs that used to grow without bound.

    .venv-5.0/bin/python benchmarks/bench_hostile.py [--sizes 1,5,50] [--json]

Text cases (``source-phong inspect --json`` run in-process in a child, stdout to /dev/null):
``{}`` pairs, duplicate keys, blank lines, one long comment, and the 193-byte proxy VMT with a
component index of 100000000 (read, resolved and translated as an import does: refused, at
no cost). Texture cases (``core.vtf.decode`` in a child): BGRA8888 cubemaps
(decoded: 4x the input) and DXT1 cubemaps (decoded: 32x). Each case runs in a fresh child; its
cost is the child's peak RSS (``VmHWM``, else ``ru_maxrss``) after the work minus the peak before it (the
interpreter and its imports), printed as bytes of memory per byte of input, and for textures as
a multiple of the decoded float32 image. Targets: text <= 20 bytes per input byte, textures
<= 1.5x the decoded image, every case < 10 s. Numbers are noisy on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TEXT_TARGET = 20.0
TEXTURE_TARGET = 1.5
TIME_TARGET = 10.0

CHILD = r"""
import os, resource, sys, time
sys.path.insert(0, sys.argv[1])
kind, path = sys.argv[2], sys.argv[3]
from source_phong_addon import cli
from source_phong_addon.core import vtf, resolve, vmt, proxies  # imports count as the baseline
import numpy
if vtf.have_sourcepp():
    from sourcepp import vtfpp  # noqa: F401 - loaded on first decode; a one-time cost, not the input's


def peak():
    # VmHWM belongs to this program's memory map; ru_maxrss also counts the parent's pages that
    # the fork copied before exec (a large parent would hide the child's own growth)
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * (1 if sys.platform == "darwin" else 1024)


before = peak()
t = time.perf_counter()
if kind == "proxy":
    from source_phong_addon.core.errors import SourcePhongError
    try:
        proxies.translate(resolve.read_material(path), 24.0)
        rc = 0
    except SourcePhongError:
        rc = 1
    decoded = 0
elif kind == "text":
    sys.stdout = open(os.devnull, "w")
    rc = cli.main(["inspect", path, "--json"])
    sys.stdout = sys.__stdout__
    decoded = 0
else:
    data = open(path, "rb").read()
    hdr, px = vtf.decode(data, path)
    rc, decoded = 0, px.nbytes
    del data
seconds = time.perf_counter() - t
after = peak()
print("RESULT", rc, after - before, seconds, decoded)
"""


def text_case(name: str, size: int) -> bytes:
    if name == "braces":
        return b"{}" * (size // 2)
    if name == "duplicate_keys":
        return b"VertexLitGeneric\n{\n" + b"$phong 1\n" * (size // 9) + b"}\n"
    if name == "blank_lines":
        return b"VertexLitGeneric\n{\n" + b"\n" * size + b"$phong 1\n}\n"
    if name == "comment":
        return b"VertexLitGeneric\n{\n// " + b"x" * size + b"\n}\n"
    raise KeyError(name)


PROXY_VMT = (b'VertexLitGeneric { "$color2" "[1 1 1]" Proxies { Sine { resultVar "$color2[100000000]" '
             b'sinePeriod 1 } } }')


def cube_vtf(fmt_id: int, block: bool, bytes_per: int, size: int) -> bytes:
    """A 7.2 cubemap (6 faces + the sphere map, one mip) of random data, written directly:
    encoding megapixels of DXT1 would take longer than the decode being measured."""
    w = max(4, size)
    face = ((w + 3) // 4) ** 2 * bytes_per if block else w * w * bytes_per
    header = struct.pack("<4sIII", b"VTF\0", 7, 2, 80)
    header += struct.pack("<HHIHH4x3f4xfiBiBBH", w, w, 0x4000, 1, 0, 0.5, 0.5, 0.5, 1.0, fmt_id, 1, -1, 0, 0, 1)
    header += bytes(80 - len(header))
    rng = np.random.default_rng(0)
    return header + rng.integers(0, 256, 7 * face, np.uint8).tobytes()


def texture_case(name: str, mb: float) -> bytes:
    target = mb * (1 << 20)
    if name == "cube_bgra8888":
        side = int((target / (7 * 4)) ** 0.5)
        return cube_vtf(12, False, 4, side)
    if name == "cube_dxt1":
        side = int((target / (7 * 0.5)) ** 0.5) // 4 * 4
        return cube_vtf(13, True, 8, side)
    raise KeyError(name)


def run_child(kind: str, path: Path) -> tuple[int, int, float, int, float]:
    t = time.perf_counter()
    run = subprocess.run([sys.executable, "-c", CHILD, str(REPO), kind, str(path)], capture_output=True, text=True,
                         timeout=600)
    wall = time.perf_counter() - t
    line = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT")]
    if not line:
        raise RuntimeError(f"{path}: {run.stderr[-2000:]}")
    _, rc, peak, seconds, decoded = line[-1].split()
    return int(rc), int(peak), float(seconds), int(decoded), wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="1,5,50", help="input sizes in MB, comma-separated")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    sizes = [float(s) for s in args.sizes.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "materials"
        folder.mkdir()
        cases = [("proxy", "proxy_index_1e8", 0.0)]
        for mb in sizes:
            cases += [("text", name, mb) for name in ("braces", "duplicate_keys", "blank_lines", "comment")]
            cases += [("texture", name, mb) for name in ("cube_bgra8888", "cube_dxt1")]
        for kind, name, mb in cases:  # each input made just before its run: the parent stays small
            path = folder / f"{name}_{mb:g}.{'vtf' if kind == 'texture' else 'vmt'}"
            if kind == "proxy":
                path.write_bytes(PROXY_VMT)
            elif kind == "text":
                path.write_bytes(text_case(name, int(mb * (1 << 20))))
            else:
                path.write_bytes(texture_case(name, mb))
            rc, peak, seconds, decoded, wall = run_child(kind, path)
            size = path.stat().st_size
            path.unlink()
            row = {"kind": kind, "case": name, "input_bytes": size, "peak_extra_bytes": peak,
                   "bytes_per_input_byte": peak / size, "seconds": seconds, "wall_seconds": wall, "rc": rc}
            if kind == "proxy":  # a fixed 193-byte file: its cost must not depend on the index
                row["ok"] = rc == 1 and peak < (1 << 20) and wall < TIME_TARGET
            elif kind == "text":
                row["ok"] = peak / size <= TEXT_TARGET and wall < TIME_TARGET
            else:
                row["decoded_bytes"] = decoded
                row["x_decoded"] = peak / decoded if decoded else None
                row["ok"] = decoded > 0 and peak / decoded <= TEXTURE_TARGET and wall < TIME_TARGET
            rows.append(row)
            if not args.json:
                extra = f"  {row['x_decoded']:.2f}x decoded" if kind == "texture" and decoded else ""
                ratio = f"{peak / size:8.2f} B/B" if kind != "proxy" else f"{size:5d} bytes"
                print(f"{name:<16} {size / (1 << 20):8.2f} MB  peak +{peak / (1 << 20):8.1f} MB  "
                      f"{ratio}{extra}  {seconds:6.2f} s ({wall:5.2f} s wall)  rc {rc}  "
                      f"{'ok' if row['ok'] else 'OVER TARGET'}", flush=True)
    if args.json:
        json.dump(rows, sys.stdout, indent=2)
        print()
    else:
        print(f"targets: text <= {TEXT_TARGET:g} B/B, textures <= {TEXTURE_TARGET:g}x decoded, < {TIME_TARGET:g} s "
              f"each; {sum(r['ok'] for r in rows)}/{len(rows)} within (noisy: a shared machine)")
    return 0 if all(r["ok"] for r in rows) else 1


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    raise SystemExit(main())
