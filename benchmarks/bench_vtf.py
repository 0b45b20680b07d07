"""VTF decode throughput: DXT5 to float32 RGBA (Mpixel/s), and the whole corpus.

    .venv-5.0/bin/python benchmarks/bench_vtf.py [--size 2048] [--repeat 5] [--json]

The DXT5 texture is made here with vtfpp (random blocks, 2048x2048 by default, since the
corpus has none that large); the time covers ``core.vtf.decode`` end to end: header validation,
the native decode and the conversion to float32 RGBA. Target: >= 100 Mpixel/s.
The corpus figure is every VTF under ../shared/corpus/vmt read and decoded once (mip 0, all
frames and faces), with sourcepp and with the srctools fallback.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from source_phong_addon.core import vtf  # noqa: E402

CORPUS = REPO.parent / "shared" / "corpus" / "vmt"
TARGET_MPX = 100.0


def make_dxt5(size: int) -> bytes:
    """A size x size DXT5 VTF of random DXT5 blocks (encoding random pixels takes seconds)."""
    from sourcepp import vtfpp

    opts = vtfpp.VTF.CreationOptions()
    opts.output_format = vtfpp.ImageFormat.DXT5
    opts.compute_mips = False
    opts.compute_thumbnail = False
    small = np.zeros((4, 4, 4), np.uint8)
    data = bytearray(vtfpp.VTF.create(small.tobytes(), vtfpp.ImageFormat.RGBA8888, 4, 4, opts).bake())
    hdr = vtf.read_header(bytes(data))
    offset = hdr.mip0_offset()
    blocks = np.random.default_rng(0).integers(0, 256, (size // 4) * (size // 4) * 16, dtype=np.uint8)
    out = bytearray(data[:offset]) + blocks.tobytes()
    out[16:20] = np.array([size, size], "<u2").tobytes()
    vtf.read_header(bytes(out))  # still a valid file
    return bytes(out)


def best_of(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    result: dict[str, object] = {}
    data = make_dxt5(args.size)
    mpx = args.size * args.size / 1e6
    for backend in ("sourcepp", "srctools"):
        vtf.decode(data, "bench.vtf", backend)  # warm up
        t = best_of(lambda b=backend: vtf.decode(data, "bench.vtf", b), args.repeat)
        result[f"dxt5_{backend}_mpx_per_s"] = round(mpx / t, 1)
        result[f"dxt5_{backend}_ms"] = round(t * 1000, 2)
    t = best_of(lambda: vtf.read_header(data), 50)
    result["header_validation_us"] = round(t * 1e6, 1)

    files = sorted(CORPUS.rglob("*.vtf"))
    blobs = [(str(p), p.read_bytes()) for p in files]
    texels = sum(int(np.prod(vtf.decode(d, p)[1].shape[:4])) for p, d in blobs)
    for backend in ("sourcepp", "srctools"):
        t0 = time.perf_counter()
        for p, d in blobs:
            vtf.decode(d, p, backend)
        result[f"corpus_{backend}_s"] = round(time.perf_counter() - t0, 3)
    result["corpus_files"] = len(blobs)
    result["corpus_mpx"] = round(texels / 1e6, 1)
    result["dxt5_target_mpx_per_s"] = TARGET_MPX
    result["dxt5_ratio_to_target"] = round(float(result["dxt5_sourcepp_mpx_per_s"]) / TARGET_MPX, 2)

    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"DXT5 {args.size}x{args.size} -> float32 RGBA (best of {args.repeat}):")
        for backend in ("sourcepp", "srctools"):
            print(
                f"  {backend:9s} {result[f'dxt5_{backend}_mpx_per_s']:8.1f} Mpixel/s"
                f"  ({result[f'dxt5_{backend}_ms']} ms)"
            )
        print(f"  target   {TARGET_MPX:8.1f} Mpixel/s  -> ratio {result['dxt5_ratio_to_target']}x")
        print(f"header validation: {result['header_validation_us']} us")
        print(
            f"corpus: {len(blobs)} VTFs, {result['corpus_mpx']} Mpixel decoded: "
            f"sourcepp {result['corpus_sourcepp_s']} s, srctools {result['corpus_srctools_s']} s"
        )
    return 0 if float(result["dxt5_sourcepp_mpx_per_s"]) >= TARGET_MPX else 1


if __name__ == "__main__":
    raise SystemExit(main())
