"""Read + resolve the whole corpus: VMTs per second (target >= 1000 VMT/s).

    .venv-5.0/bin/python benchmarks/bench_ingest.py [--repeat N] [--corpus DIR]

Prints three side-by-side rates measured in this run: the KeyValues reader alone, read + evaluate +
resolve with a shared game file system (the batch-import case), and the same with a fresh
GameFileSystem.for_vmt per file (the one-off `inspect` case); plus srctools' Keyvalues.parse on
the same texts as a reference point, and the ratios.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from source_phong_addon.core.filesystem import GameFileSystem  # noqa: E402
from source_phong_addon.core.keyvalues import decode, parse  # noqa: E402
from source_phong_addon.core.resolve import read_material  # noqa: E402


def rate(fn, items, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        for it in items:
            fn(it)
        best = min(best, time.perf_counter() - t)
    return len(items) / best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corpus", default=str(REPO.parent / "shared" / "corpus" / "vmt"))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    paths = sorted(Path(args.corpus).rglob("*.vmt"))
    if not paths:
        print(f"no VMTs under {args.corpus}", file=sys.stderr)
        return 1
    texts = [(decode(p.read_bytes()), str(p)) for p in paths]
    shared: dict[Path, GameFileSystem] = {}

    def fs_for(p: Path) -> GameFileSystem:
        key = next((q for q in p.parents if q.name.lower() == "materials"), p.parent)
        if key not in shared:
            shared[key] = GameFileSystem.for_vmt(p)
        return shared[key]

    for p in paths:  # warm the shared file systems' folder listings
        fs_for(p)
    r_parse = rate(lambda t: parse(*t), texts, args.repeat)
    r_shared = rate(lambda p: read_material(p, fs=fs_for(p)), paths, args.repeat)
    r_fresh = rate(lambda p: read_material(p), paths, args.repeat)
    try:
        from srctools.keyvalues import Keyvalues

        def st(t):
            try:
                Keyvalues.parse(t[0], t[1], allow_escapes=False)
            except Exception:  # broad on purpose: srctools' own parser, timed on broken files too
                pass

        r_srctools = rate(st, texts, args.repeat)
    except ImportError:  # pragma: no cover
        r_srctools = float("nan")
    print(f"corpus: {len(paths)} VMTs, best of {args.repeat}")
    print(f"  KeyValues reader only                 {r_parse:9.0f} VMT/s")
    ratio = r_parse / r_srctools
    print(f"  srctools Keyvalues.parse (reference)  {r_srctools:9.0f} VMT/s   ratio ours/srctools {ratio:.2f}")
    print(f"  read + resolve, shared file system    {r_shared:9.0f} VMT/s")
    print(f"  read + resolve, fresh fs per VMT      {r_fresh:9.0f} VMT/s   ratio shared/fresh {r_shared / r_fresh:.2f}")
    ok = r_shared >= 1000
    print(f"target >= 1000 VMT/s (read + resolve): {'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
