"""The accuracy report's figures, drawn with matplotlib (the ``report`` extra of the command line,
never a dependency of the extension).

Each function returns a ``matplotlib.figure.Figure`` (no pyplot, no global state: a Figure on
an Agg canvas, so nothing needs a display), which :func:`save` rasterises and writes through
core.png, the project's one PNG writer. Tests read the axes' titles and legends from the
returned Figure. :func:`available` says whether matplotlib can be imported; the report writes
its tables without it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.png import write_png
from .compare import BOUND, to_8bit

INSTALL_HINT = "pip install 'source-phong[report]' (matplotlib==3.10.8)"
MODE_NAMES = {"source": "Source-exact", "blender": "Blender-lit", "sourceio": "SourceIO's Principled",
              "plumber": "Plumber's Principled"}
ENGINE_NAMES = {"cycles": "Cycles", "eevee": "EEVEE"}
CONFIG_NAMES = {"bsdf": "Blender-lit fitted GGX", "multi_ggx": "Blender-lit multiscatter GGX",
                "osl": "Blender-lit OSL lobe", "sourceio": "SourceIO's Principled", "plumber": "Plumber's Principled"}
# colour by mode / configuration (tab10), line style by engine
COLOURS = {"source": "tab:green", "blender": "tab:blue", "bsdf": "tab:blue", "multi_ggx": "tab:cyan",
           "osl": "tab:purple", "sourceio": "tab:orange", "plumber": "tab:red"}
MARKERS = {"source": "o", "blender": "s", "bsdf": "s", "multi_ggx": "v", "osl": "D", "sourceio": "^",
           "plumber": "P"}
STYLES = {"cycles": "-", "eevee": "--"}
LOG_FLOOR = 0.01  # 8-bit levels: errors below are drawn at this value on log axes (Source-exact's p99 is often 0)
DPI = 100


def available() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _figure(width: float, height: float) -> Any:
    """A Figure on an Agg canvas, ``width`` × ``height`` inches at DPI. Axes are placed by hand
    (a layout engine costs several draws per figure, and the full report draws ~50)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def rasterise(fig: Any) -> np.ndarray:
    """The figure's pixels, (H, W, 4) uint8, as Agg draws them."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


def save(fig: Any, path: Path) -> dict[str, Any]:
    """Rasterise ``fig`` and write it as PNG; returns {"width", "height"} in pixels."""
    px = rasterise(fig)
    write_png(path, px, level=6)  # figures are written once and embedded in report.html: smaller beats faster
    return {"width": int(px.shape[1]), "height": int(px.shape[0])}


def series_label(engine: str, mode: str) -> str:
    return f"{ENGINE_NAMES.get(engine, engine)} · {MODE_NAMES.get(mode, CONFIG_NAMES.get(mode, mode))}"


def error_vs_time(series: Mapping[str, Sequence[Mapping[str, float]]], bound: float = BOUND) -> Any:
    """RMSE and p99 (8-bit sRGB levels, the mean over materials) against the render's wall-clock
    time, log-log, one line per "engine/mode" of ``series`` (report.mean_series); each point is
    one sample count, written beside it. The 2/255 bound is the dotted line."""
    fig = _figure(14.0, 5.0)
    axes = fig.subplots(1, 2)
    fig.subplots_adjust(left=0.055, right=0.79, bottom=0.11, top=0.87, wspace=0.2)
    for ax, metric, name in zip(axes, ("rmse", "p99"), ("RMSE", "99th-percentile error"), strict=True):
        for key, points in series.items():
            engine, mode = key.split("/")
            xs = [p["seconds"] for p in points]
            ys = [max(p[metric], LOG_FLOOR) for p in points]
            ax.plot(xs, ys, linestyle=STYLES.get(engine, "-"), marker=MARKERS.get(mode, "o"),
                    color=COLOURS.get(mode, "k"), label=series_label(engine, mode))
            for p, x, y in zip(points, xs, ys, strict=True):
                ax.annotate(f"{p['samples']:g}", (x, y), textcoords="offset points", xytext=(4, 3), fontsize=7,
                            color=COLOURS.get(mode, "k"))
        ax.axhline(bound, color="k", linestyle=":", linewidth=1.2, label=f"bound {bound:g}/255 (Source-exact, max)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("render time per image (s, wall-clock)")
        ax.set_ylabel(f"{name} (8-bit sRGB levels)")
        ax.set_title(f"{name} against render time")
        ax.grid(True, which="both", alpha=0.25)
    axes[1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    fig.suptitle(f"Full images against the model: mean over materials, one point per sample count"
                 f" (numbers: samples; values below {LOG_FLOOR:g} drawn at {LOG_FLOOR:g})", fontsize=10)
    return fig


def specular_vs_exponent(rows: Sequence[Mapping[str, Any]], bounds: Mapping[str, float]) -> Any:
    """The lobe alone under one point light: RMSE relative to the engine's specular peak, in %,
    against the exponent k (log-log), one line per "engine/config"; the bounds as horizontal lines."""
    fig = _figure(11.0, 5.5)
    ax = fig.subplots()
    fig.subplots_adjust(left=0.08, right=0.7, bottom=0.1, top=0.93)
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["engine"], r["config"]), []).append(r)
    for (engine, config), rs in groups.items():
        rs = sorted(rs, key=lambda r: r["k"])
        ys = [max(100.0 * r["rel_rmse"], 1e-6) for r in rs]
        ax.plot([r["k"] for r in rs], ys, linestyle=STYLES.get(engine, "-"), marker=MARKERS.get(config, "o"),
                color=COLOURS.get(config, "k"), label=series_label(engine, config))
    for key, style, text in (("bsdf_median", "--", "fitted GGX median bound"),
                             ("bsdf_worst", ":", "fitted GGX worst bound"), ("osl_worst", "-.", "OSL worst bound")):
        if key in bounds:
            ax.axhline(100.0 * bounds[key], color="0.3", linestyle=style, linewidth=1.0,
                       label=f"{text} {100.0 * bounds[key]:g}%")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("Phong exponent k ($phongexponent)")
    ax.set_ylabel("specular RMSE / engine specular peak (%)")
    ax.set_title("Specular lobe error against exponent (one point light, black world)")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    return fig


def signed_difference(rendered: np.ndarray, expected: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """render − model in 8-bit sRGB levels, per pixel the channel of largest magnitude (its
    sign kept); NaN outside ``mask`` (the silhouette and the background, not measured)."""
    d = to_8bit(rendered) - to_8bit(expected)
    idx = np.abs(d).argmax(axis=-1)[..., None]
    out = np.take_along_axis(d, idx, axis=-1)[..., 0]
    return np.where(mask, out, np.nan)


def panel_size(resolution: int, least: int = 256) -> int:
    """Panel width in pixels: the smallest whole multiple of ``resolution`` of at least ``least``
    (whole multiples keep nearest-neighbour pixels square and even)."""
    return resolution * max(1, -(-least // resolution))


def triptych(images: tuple[np.ndarray, np.ndarray, np.ndarray], title: str, panel_px: int | None = None) -> Any:
    """render | model | signed difference (diverging colour map, symmetric about 0, with its
    colour bar in 8-bit levels), each panel ``panel_px`` pixels square (default
    :func:`panel_size`), under ``title``."""
    rendered, expected, mask = images
    panel_px = panel_px or panel_size(rendered.shape[1])
    diff = signed_difference(rendered, expected, mask)
    finite = diff[np.isfinite(diff)]
    peak = float(np.abs(finite).max()) if finite.size else 0.0
    # the scale: at least ±2 × the bound, so a Source-exact difference (within the bound) reads pale
    limit = max(2.0 * BOUND, math.ceil(peak))
    p, gap, bottom, head = panel_px / DPI, 0.08, 0.08, 0.75  # inches: panel, gaps, margin, titles above
    width, height = 3 * p + 4 * gap + 1.0, p + bottom + head
    fig = _figure(width, height)

    def at(x: float, w: float) -> Any:
        return fig.add_axes((x / width, bottom / height, w / width, p / height))

    axes = [at(gap + i * (p + gap), p) for i in range(3)]
    for ax, img, name in zip(axes[:2], (rendered, expected), ("render", "model (core.model)"), strict=True):
        ax.imshow(to_8bit(img) / 255.0, interpolation="nearest")
        ax.set_title(name, fontsize=9)
    from matplotlib import colormaps

    cmap = colormaps["RdBu_r"].copy()
    cmap.set_bad("0.85")  # not measured: background and silhouette
    im = axes[2].imshow(diff, cmap=cmap, vmin=-limit, vmax=limit, interpolation="nearest")
    axes[2].set_title("render − model (grey: not measured)", fontsize=9)
    fig.colorbar(im, cax=at(3 * (p + gap) + gap, 0.15), label="8-bit sRGB levels")
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title, fontsize=9, y=1.0 - 0.05 / height, va="top")
    return fig


def triptych_title(material: str, engine: str, mode: str, row: Mapping[str, Any]) -> str:
    name = material.replace("\\", "/").rsplit("/", 1)[-1]
    return (f"{name} · {series_label(engine, mode)} · {row['samples']} sample{'s' if row['samples'] != 1 else ''},"
            f" {row['seconds']:.2f} s · {row.get('resolution', '?')} px\n"
            f"max {row['max']:.3g}, RMSE {row['rmse']:.3g}, p99 {row['p99']:.3g} (8-bit levels)")


def contact_sheet(tiles: Sequence[np.ndarray], labels: Sequence[str], columns: int, tile_px: int = 160) -> Any:
    """Tiles (each (H, W, 3) sRGB 0..1) in a grid, each labelled under it (material, error)."""
    rows = -(-len(tiles) // columns)
    p, gap, text = tile_px / DPI, 0.1, 0.4  # inches: tile, gap, label lines under each tile
    width, height = columns * (p + gap) + gap, rows * (p + text + gap) + gap
    fig = _figure(width, height)
    for i, (t, label) in enumerate(zip(tiles, labels, strict=True)):
        r, c = divmod(i, columns)
        x, y = gap + c * (p + gap), height - (gap + r * (p + text + gap) + p)
        ax = fig.add_axes((x / width, y / height, p / width, p / height))
        ax.imshow(np.clip(t[..., :3], 0.0, 1.0), interpolation="nearest")
        ax.set_axis_off()
        ax.text(0.5, -0.03, label, transform=ax.transAxes, ha="center", va="top", fontsize=7)
    return fig
