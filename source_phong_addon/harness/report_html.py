"""report.html: the accuracy report on one self-contained page (harness/report.py's summary).

Order: the verdicts (for each engine and mode: error floor, time to reach it, bound met?), the
figures (embedded as data URIs; the files are beside it in figures/ too), the extreme suite as a
grid of verdict tiles by case and engine, then the tables. Needs no matplotlib: without it the
page says how to get the figures.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .figures import ENGINE_NAMES, MODE_NAMES, series_label

TILE_CLASSES = ("exact", "approximate", "limit", "finite", "fail")
TILE_HELP = {"exact": "Source-exact within 2/255 of the model", "approximate": "Blender-lit, finite, no bound",
             "limit": "past the bound where the engine cannot follow (hover for which limit)",
             "finite": "light probe: no NaN / Inf", "fail": "non-finite, or Source-exact beyond 2/255"}
CSS = """
body{font:14px/1.45 system-ui,sans-serif;margin:1.5em auto;max-width:1300px;padding:0 1em;color:#222}
h1{font-size:1.5em}h2{margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #ccc;padding:3px 7px;text-align:left}
th{background:#f2f2f2}td.num{text-align:right;font-variant-numeric:tabular-nums}
.yes{background:#d8f5d0}.no{background:#f9d4d0}.note{background:#fff4cc;padding:.6em;border:1px solid #e6c200}
figure{margin:.8em 0}img{max-width:100%;height:auto;image-rendering:pixelated}
figcaption{font-size:.9em;color:#555}.grid{display:flex;flex-wrap:wrap;gap:10px}
.tile{display:inline-block;min-width:7.5em;padding:2px 5px;margin:1px;border-radius:3px;font-size:.85em}
.exact{background:#2e7d32;color:#fff}.approximate{background:#90caf9}.limit{background:#ffcc80}
.finite{background:#c5e1a5}.fail{background:#c62828;color:#fff}
"""


def tile_class(verdict: str) -> str:
    """exact / approximate / limit / finite / fail, from a row's verdict text."""
    v = verdict.lower()
    for name in ("exact", "approximate", "limit", "finite"):
        if v.startswith(name):
            return name
    return "fail"


def _esc(v: Any) -> str:
    return html.escape(str(v), quote=True)


def _num(v: float, fmt: str = ".3g", unit: str = "") -> str:
    return f'<td class="num">{format(v, fmt)}{unit}</td>'


def _td(v: Any) -> str:
    return f"<td>{_esc(v)}</td>"


def _int(v: int) -> str:
    return f'<td class="num">{v}</td>'


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], table_id: str = "", attrs: Sequence[str] = ()
           ) -> list[str]:
    """A table of pre-rendered cells; ``attrs``: per row, attributes of its <tr>."""
    out = [f'<table id="{table_id}">' if table_id else "<table>",
           "<tr>" + "".join(f"<th>{_esc(h)}</th>" for h in head) + "</tr>"]
    out += [f"<tr{(' ' + attrs[i]) if i < len(attrs) else ''}>" + "".join(r) + "</tr>" for i, r in enumerate(rows)]
    return out + ["</table>"]


def _img(out: Path, f: Mapping[str, Any]) -> str:
    data = base64.b64encode((out / f["file"]).read_bytes()).decode("ascii")
    return (f'<figure><img src="data:image/png;base64,{data}" data-file="{_esc(f["file"])}"'
            f' width="{f["width"]}" height="{f["height"]}" alt="{_esc(f["title"])}">'
            f"<figcaption>{_esc(f['title'])}</figcaption></figure>")


def verdict_table(s: Mapping[str, Any]) -> list[str]:
    """The verdicts table (id "verdicts"; each row names its engine and mode in data- attributes)."""
    vs = s.get("verdicts", [])
    head = ("engine", "mode", "floor RMSE (levels)", "p99 at floor (levels)", "samples to floor",
            "seconds per render at floor", "bound", "measured", "meets bound")
    rows = [(_td(ENGINE_NAMES.get(v["engine"], v["engine"])), _td(MODE_NAMES.get(v["mode"], v["mode"])),
             _num(v["floor_rmse"]), _num(v["p99"]), f'<td class="num">{v["samples"]} of {v["max_samples"]}</td>',
             _num(v["seconds"]), _td(v["bound"]), _td(v["measured"]),
             f'<td class="{"yes" if v["meets"] else "no"}">{"yes" if v["meets"] else "no"}</td>') for v in vs]
    attrs = [f'data-engine="{_esc(v["engine"])}" data-mode="{_esc(v["mode"])}"' for v in vs]
    return _table(head, rows, "verdicts", attrs)


def extreme_grid(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Rows: cases; columns: engines; in each cell one tile per mode (hover: the verdict text)."""
    engines = list(dict.fromkeys(r["engine"] for r in rows))
    cases = list(dict.fromkeys(r["case"] for r in rows))
    cell: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        cell.setdefault((r["case"], r["engine"]), []).append(r)
    out = ['<table id="extremes">', "<tr><th>case</th>" + "".join(
        f"<th>{_esc(ENGINE_NAMES.get(e, e))}</th>" for e in engines) + "</tr>"]
    for case in cases:
        tds = []
        for e in engines:
            tiles = [f'<span class="tile {tile_class(r["verdict"])}" data-mode="{_esc(r["mode"])}"'
                     f' title="{_esc(r["verdict"])}">{_esc(MODE_NAMES.get(r["mode"], r["mode"]))}:'
                     f" {tile_class(r['verdict'])}</span>" for r in cell.get((case, e), [])]
            tds.append("<td>" + "".join(tiles) + "</td>")
        out.append(f"<tr><td>{_esc(case)}</td>{''.join(tds)}</tr>")
    out.append("</table>")
    legend = " ".join(f'<span class="tile {c}">{c}</span> {_esc(TILE_HELP[c])}' for c in TILE_CLASSES)
    return out + [f"<p>{legend}</p>"]


def html_page(s: Mapping[str, Any], out: Path) -> str:
    """The page for summary ``s``, whose figure files lie under ``out``."""
    title = (f"Source Phong accuracy report: Blender {s['blender']}, {s['resolution']} px,"
             f" {'quick' if s['quick'] else 'full'}")
    body = [f"<h1>{_esc(title)}</h1>", f"<p>{_esc(s['platform'])}. Errors in 8-bit sRGB levels against the model"
            " (core.model) on non-silhouette pixels; seconds: wall-clock of one render.</p>",
            "<h2>Verdicts: which mode and engine, and how long until it is at its floor</h2>",
            "<p>Mean over materials; the floor is the first sample count within 10% + 0.01 level of the lowest"
            " RMSE measured; the seconds of a series' first render include its shader compilation (EEVEE"
            " compiles each material once). SourceIO's and Plumber's Principled setups are held to"
            " Blender-lit's bound for comparison.</p>", *verdict_table(s)]
    figs = s.get("figures", [])
    if s.get("figures_note"):
        body.append(f'<p class="note">{_esc(s["figures_note"])}</p>')
    plots = [f for f in figs if f["kind"] != "material"]
    if plots:
        body += ["<h2>Figures</h2>", *[_img(out, f) for f in plots]]
    body += ["<h2>Extreme cases</h2>", *extreme_grid(s.get("extremes", []))]
    materials = [f for f in figs if f["kind"] == "material"]
    if materials:
        body += ["<h2>Per material: render | model | signed difference, at the floor</h2>", '<div class="grid">',
                 *[_img(out, f) for f in materials], "</div>"]
    body += ["<h2>Tables</h2>", "<h3>Specular lobe (RMSE / engine specular peak)</h3>"]
    body += _table(("engine · configuration", "median", "worst", "n"), [
        (_td(series_label(*key.split("/"))), _num(100 * v["median"], unit="%"), _num(100 * v["worst"], unit="%"),
         _int(v["n"])) for key, v in s.get("specular_summary", {}).items()])
    body += ["<h3>Error floors per material</h3>"]
    body += _table(("engine · mode", "material", "floor RMSE", "samples", "seconds", "of max samples"), [
        (_td(series_label(f["engine"], f["mode"])), _td(f["material"]), _num(f["floor_rmse"]), _int(f["samples"]),
         _num(f["seconds"]), _int(f["max_samples"])) for f in s.get("floors", []) if f["material"] != "all"])
    body += ["<h3>Every render</h3>"]
    rows = []
    for r in s.get("images", []):
        cells = [_td(r["material"]), _td(series_label(r["engine"], r["mode"]))]
        if "error" in r:
            rows.append(cells + [f'<td colspan="6">FAILED: {_esc(r["error"])}</td>'])
            continue
        sr = r.get("specular_rel_rmse")
        rows.append(cells + [_int(r["samples"]), _num(r["seconds"]), _num(r["max"]), _num(r["rmse"]), _num(r["p99"]),
                             _num(100 * sr, unit="%") if sr is not None else "<td></td>"])
    body += _table(("material", "engine · mode", "samples", "seconds", "max", "RMSE", "p99", "specular rel RMSE"),
                   rows)
    body += ["<h3>Extreme cases in detail</h3>"]
    body += _table(("case", "engine · mode", "NaN", "Inf", "> 65504", "max / beauty max", "RMSE", "verdict"), [
        (_td(r["case"]), _td(series_label(r["engine"], r["mode"])), _int(r["nan"]), _int(r["inf"]),
         _int(r["over_half"]), _num(r["max"] if "max" in r else r.get("beauty_max", float("nan"))),
         _num(r.get("rmse", float("nan"))), _td(r["verdict"])) for r in s.get("extremes", [])])
    if s.get("extremes_cross_engine"):
        body += ["<h3>EEVEE against Cycles (same case and mode, 8-bit levels)</h3>"]
        body += _table(("case", "mode", "max", "RMSE", "pixels"), [
            (_td(r["case"]), _td(MODE_NAMES.get(r["mode"], r["mode"])), _num(r["max"]), _num(r["rmse"]),
             _int(r["pixels"])) for r in s["extremes_cross_engine"]])
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_esc(title)}</title><style>{CSS}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")
