"""``source-phong compare MATERIAL.vmt``: render it, evaluate the model on the render's
G-buffer and print the error (8-bit sRGB levels, non-silhouette pixels; ``--json``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import cli
from . import render_cmd

HELP = "render a material and print its error against the model (max/RMSE/p99 per channel)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    render_cmd.add_arguments(parser, folder=False)
    parser.add_argument("--bound", type=float, default=2.0, help="pass bound in 8-bit levels (default 2)")


def run(args: argparse.Namespace) -> int:
    render_cmd.check(args)
    path = Path(args.path)
    if not path.is_file():
        raise cli.UsageError(f"{path}: expected a .vmt file")
    out = Path(args.out or Path("out/compare") / path.with_suffix(".exr").name)
    try:
        entry = render_cmd.render_one(args, path, out, compare=True)
    except (ValueError, OSError) as exc:
        cli.emit(args, {"material": str(path), "error": str(exc)}, f"{path}: {exc}")
        return cli.EXIT_FAILED
    entry.pop("_beauty")
    m = entry["metrics"]
    ok = m["pixels"] > 0 and m["max_all"] <= args.bound
    entry["passes"] = ok
    from ..harness.compare import metrics_text

    verdict = "ok" if ok else ("OVER the bound" if m["pixels"] else "FAILED: nothing to compare")
    text = f"{path} [{args.engine}, {args.scene}, {args.resolution}px]: {metrics_text(m)}: {verdict}"
    cli.emit(args, entry, text)
    return cli.EXIT_OK if ok else cli.EXIT_FAILED
