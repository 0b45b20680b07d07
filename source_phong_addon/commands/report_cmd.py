"""``source-phong report [--quick] --out DIR``: the accuracy report (harness/report.py).

Renders the canonical sphere for the sample materials and the corpus's phong materials (a few
with --quick) in Source-exact and Blender-lit mode, in Cycles and EEVEE, over a sweep of sample
counts, plus the specular-lobe sweep (fit, Cycles OSL lobe, SourceIO / Plumber anchors) and the
extreme suite. Writes DIR/report.html (verdicts first, figures embedded), DIR/report.md,
DIR/summary.json (docs/report.md) and, with matplotlib (``pip install 'source-phong[report]'``),
DIR/figures/*.png; without it the rest is written and the output says how to get the figures.
Exit 1 when the specular lobe misses its bounds (docs/report.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import cli
from ..core.errors import SourcePhongError

HELP = "render the accuracy report: error against time, both modes, both engines, anchors, extremes"
REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_vmts"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--quick", action="store_true", help="small resolution, few samples, few materials")
    parser.add_argument("--resolution", type=int, default=None, help="square image size (default 48 quick, 96)")
    parser.add_argument("--materials", type=int, default=None, help="at most this many materials")
    parser.add_argument("--engine", action="append", choices=("cycles", "eevee"), help="engines (default both)")
    parser.add_argument("--vmt", action="append", default=[], help="extra .vmt files (or folders)")


def _phong_vmts(folder: Path) -> list[Path]:
    out = []
    for p in sorted(folder.rglob("*.vmt")):
        try:
            text = p.read_text(errors="replace").lower()
        except OSError:
            continue
        if '"$phong"' in text or "$phong " in text or "$phong\t" in text:
            out.append(p)
    return out


def run(args: argparse.Namespace) -> int:
    from ..core.ingest import load
    from ..harness import report
    from ..harness.corpus import corpus_root

    quick = bool(args.quick)
    limit = args.materials if args.materials is not None else (4 if quick else 6)  # ~10 min full on 2 cores
    if limit < 0:
        raise cli.UsageError("--materials must be >= 0")
    paths: list[Path] = []
    for v in args.vmt:
        p = Path(v)
        if not p.exists():
            raise cli.UsageError(f"no such file or folder: {v}")
        paths += sorted(p.rglob("*.vmt")) if p.is_dir() else [p]
    samples = sorted(SAMPLES.rglob("*.vmt"))
    root = corpus_root()  # optional: SOURCE_PHONG_CORPUS or ../shared/corpus/vmt
    corpus = _phong_vmts(root) if root is not None else []
    half = max(limit // 2, 1)
    paths += samples[:half] + corpus[: max(limit - min(len(samples), half), 0)]
    materials, skipped = [], []
    for p in paths[: max(limit, len(args.vmt))]:
        try:
            m, tex, _ = load(p)
        except (SourcePhongError, OSError) as exc:  # a bad file is listed in the output
            skipped.append(f"{p}: {exc}")
            continue
        materials.append((m, tex))
    resolution = args.resolution or (48 if quick else 96)
    summary = report.run_report(Path(args.out), materials, quick=quick, resolution=resolution,
                                engines=tuple(args.engine or ("cycles", "eevee")))
    summary["skipped"] = skipped
    b = report.SPECULAR_BOUNDS
    ok = True
    lines = []
    for key, v in summary["specular_summary"].items():
        lines.append(f"{key:20s} median {100 * v['median']:6.2f}%  worst {100 * v['worst']:6.2f}%")
        if key.endswith("/bsdf"):
            ok &= v["median"] <= b["bsdf_median"] and v["worst"] <= b["bsdf_worst"]
        if key.endswith("/osl"):
            ok &= v["worst"] <= b["osl_worst"]
    for v in summary["verdicts"]:
        lines.append(f"{v['engine']}/{v['mode']:9s} floor RMSE {v['floor_rmse']:7.3g} levels at {v['samples']:3d}"
                     f" samples ({v['seconds']:.3g} s)  {'meets' if v['meets'] else 'MISSES'} {v['bound']}")
    lines.append(f"wrote {Path(args.out) / 'report.html'}, report.md and summary.json")
    if summary["figures_note"]:
        lines.append(summary["figures_note"])
    cli.emit(args, {"out": args.out, "specular_summary": summary["specular_summary"], "verdicts": summary["verdicts"],
                    "ok": ok, "skipped": skipped, "figures": len(summary["figures"]),
                    "figures_note": summary["figures_note"]}, "\n".join(lines))
    return cli.EXIT_OK if ok else cli.EXIT_FAILED
