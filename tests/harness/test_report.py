"""The quick accuracy report runs end to end (Cycles, small resolution, few samples), and its
page: every figure report.html names is there at its stated size, its verdicts are summary.json's."""

from __future__ import annotations

import base64
import json
import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

from source_phong_addon.core.params import Exponent, SourceMaterial
from source_phong_addon.harness.compare import BOUND

REPO = Path(__file__).resolve().parents[2]
LOBE = SourceMaterial(path="lobe", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                      exponent=Exponent("constant", 16.0), fresnel_ranges=(1.0, 1.0, 1.0))


@pytest.mark.render
def test_quick_report_cycles(tmp_path, samples):
    from source_phong_addon.core.ingest import load
    from source_phong_addon.harness import report

    vmt = sorted(samples.rglob("*.vmt"))[0]
    m, tex, _ = load(vmt)
    # the figures re-rendered at their own resolution, as the full report does at >= 256 px
    summary = report.run_report(tmp_path, [(m, tex)], quick=True, resolution=32, engines=("cycles",),
                                figure_resolution=40)
    assert (tmp_path / "report.md").read_text().startswith("# Source Phong accuracy report")
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["format"] == "source-phong-report/2"
    assert (tmp_path / data["plot"]["file"]).is_file() and data["figures_note"] is None
    _check_page(tmp_path, data)
    # Source-exact within 2/255 of the model at 1 sample
    exact = [r for r in summary["images"] if r["mode"] == "source" and r["samples"] == 1]
    assert exact and all(r["max"] <= BOUND for r in exact), exact
    # one figure per material, engine and mode, on the row at the series' floor
    marked = {(r["mode"], r["figure"]) for r in summary["images"] if "figure" in r}
    assert {mode for mode, _ in marked} == set(report.MODES + report.ANCHOR_MODES)
    assert {f for _, f in marked} == {f["file"] for f in data["figures"] if f["kind"] == "material"}
    assert all(f["resolution"] == 40 for f in data["figures"] if f["kind"] == "material")
    assert all(r["resolution"] == 32 for r in data["images"])
    s = summary["specular_summary"]
    assert s["cycles/bsdf"]["median"] <= 0.05 and s["cycles/bsdf"]["worst"] <= 0.10
    assert s["cycles/osl"]["worst"] <= 0.02
    assert s["cycles/bsdf"]["median"] < min(s["cycles/sourceio"]["median"], s["cycles/plumber"]["median"])
    # extreme suite: nothing non-finite in either mode; Source-exact within 2/255 in every case
    cases = {r["case"] for r in summary["extremes"]}
    assert {e.label for e in report.QUICK_EXTREMES} <= cases
    for r in summary["extremes"]:
        assert r["nan"] == 0 and r["inf"] == 0, r
        assert not r["verdict"].startswith("FAIL"), r
        if r["mode"] == "source" and "max" in r:
            assert r["max"] <= BOUND, r
            assert r["normal_length_min"] > 0.99, r  # zero-length texels fall back to the vertex normal
        if r["mode"] == "source" and "beauty_max" in r:
            assert r["over_half"] == 0 and r["beauty_max"] <= report.HALF_MAX, r  # the half-float guard
    # error floors per engine and mode, in the summary and the report
    floors = {(f["engine"], f["mode"]) for f in data["floors"] if f["material"] == "all"}
    assert floors == {("cycles", mode) for mode in report.MODES + report.ANCHOR_MODES}
    assert all(f["samples"] in (1, 4, 16) and f["seconds"] > 0 for f in data["floors"])
    assert "Error floor" in (tmp_path / "report.md").read_text()
    # the verdicts: Source-exact and the fitted lobe meet their bounds (asserted above), the anchors
    # miss Blender-lit's (their lobe error is above the fit's, asserted above too)
    meets = {v["mode"]: v["meets"] for v in data["verdicts"]}
    assert meets["source"] and meets["blender"], data["verdicts"]
    _check_figures_read_back(data)


class _Page(HTMLParser):
    """The <img> tags, and the verdicts table's rows (attributes of each <tr>, its cells' text)."""

    def __init__(self) -> None:
        super().__init__()
        self.images: list[dict[str, str]] = []
        self.verdicts: list[tuple[dict[str, str], list[str]]] = []
        self._table: str | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a)
        elif tag == "table":
            self._table = a.get("id")
        elif tag == "tr" and self._table == "verdicts" and "data-engine" in a:
            self.verdicts.append((a, []))
        elif tag == "td" and self._table == "verdicts" and self.verdicts:
            self._cell = []

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self.verdicts[-1][1].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _check_page(out: Path, data: dict) -> None:
    """report.html embeds every figure summary.json lists: the data URI is the file's bytes, the
    file is a non-empty PNG of the width and height the page and the summary state."""
    from source_phong_addon.core.png import png_size

    page = _Page()
    text = (out / "report.html").read_text(encoding="utf-8")
    page.feed(text)
    assert text.index('id="verdicts"') < text.index("<img")  # the verdicts come first, then figures
    named = {img["data-file"]: img for img in page.images}
    stated = {f["file"]: f for f in data["figures"]}
    assert set(named) == set(stated) and len(named) == len(page.images)
    assert {"figures/error_vs_time.png", "figures/specular_vs_exponent.png"} <= set(named)
    for name, img in named.items():
        raw = (out / name).read_bytes()
        assert len(raw) > 1000, name
        assert png_size(raw) == (int(img["width"]), int(img["height"])) == (stated[name]["width"],
                                                                              stated[name]["height"]), name
        assert base64.b64decode(img["src"].removeprefix("data:image/png;base64,")) == raw, name
    for f in stated.values():
        if f["kind"] == "material":  # three panels of at least 256 px across, and a colour bar
            assert f["width"] >= 3 * 256 and f["height"] >= 256, f
    # the verdict table is summary.json's verdicts, row for row (numbers printed to 3 significant
    # digits: equal within half a unit of the third digit)
    assert len(page.verdicts) == len(data["verdicts"])
    for (attrs, cells), v in zip(page.verdicts, data["verdicts"], strict=True):
        assert (attrs["data-engine"], attrs["data-mode"]) == (v["engine"], v["mode"])
        for cell, key in ((cells[2], "floor_rmse"), (cells[3], "p99"), (cells[5], "seconds")):
            assert float(cell) == pytest.approx(v[key], rel=5e-3), (cell, key, v)
        assert cells[4] == f"{v['samples']} of {v['max_samples']}"
        assert (cells[6], cells[7], cells[8]) == (v["bound"], v["measured"], "yes" if v["meets"] else "no")


def _check_figures_read_back(data: dict) -> None:
    """The error-against-time figure drawn from summary.json read back: titles, axes and legend
    through matplotlib's own objects."""
    from source_phong_addon.harness import figures

    fig = figures.error_vs_time(data["error_vs_time"])
    rmse, p99 = fig.axes[:2]
    assert rmse.get_title() == "RMSE against render time"
    assert p99.get_title() == "99th-percentile error against render time"
    assert rmse.get_xscale() == rmse.get_yscale() == "log"
    assert rmse.get_xlabel() == "render time per image (s, wall-clock)"
    assert rmse.get_ylabel() == "RMSE (8-bit sRGB levels)"
    legend = [t.get_text() for t in p99.get_legend().get_texts()]
    assert legend == [figures.series_label(*key.split("/")) for key in data["error_vs_time"]] + [
        "bound 2/255 (Source-exact, max)"]
    assert "Cycles · SourceIO's Principled" in legend and "Cycles · Plumber's Principled" in legend


@pytest.mark.render
def test_report_without_matplotlib(tmp_path):
    """With matplotlib unimportable the command still writes summary.json, report.md and
    report.html, draws no figure, and says how to get them."""
    code = ("import sys; sys.modules['matplotlib'] = None\n"
            "from source_phong_addon.cli import exit_process, main\nexit_process(main(sys.argv[1:]))")
    args = ["report", "--quick", "--engine", "cycles", "--materials", "1", "--resolution", "16", "--out", str(tmp_path)]
    proc = subprocess.run([sys.executable, "-c", code, *args], cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode in (0, 1), proc.stderr[-3000:]  # 1: a lobe bound missed at 16 px, still a report
    assert "matplotlib is not installed" in proc.stdout and "pip install 'source-phong[report]'" in proc.stdout
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["figures"] == [] and "pip install" in data["figures_note"]
    assert not (tmp_path / "figures").exists()
    assert data["figures_note"] in (tmp_path / "report.md").read_text()
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "<img" not in page and 'id="verdicts"' in page and 'id="extremes"' in page


@pytest.mark.render
def test_extremes_eevee(tmp_path):
    """One EEVEE case per hazard of its own: zero-length normals (its Normal Map node returns 0,
    where Cycles falls back itself) and the half-float beauty (saturates at 65504)."""
    from source_phong_addon.harness import report

    folder = report.write_extreme_files(tmp_path)
    case = next(e for e in report.EXTREMES if e.label == "normal map: zero-length texels")
    rows = report.extreme_suite("eevee", LOBE, folder, resolution=32, cases=[case], bright=(1e5,))
    for r in rows:
        assert r["nan"] == 0 and r["inf"] == 0, r
    exact = next(r for r in rows if r["case"] == case.label and r["mode"] == "source")
    assert exact["max"] <= BOUND and exact["normal_length_min"] > 0.99, exact
    bright = {r["mode"]: r for r in rows if r["case"].startswith("light")}
    assert bright["source"]["beauty_max"] == pytest.approx(report.HALF_MAX) and bright["source"]["over_half"] == 0
    assert 0 < bright["blender"]["beauty_max"] <= report.HALF_MAX  # EEVEE saturates, never Inf


def test_report_cli_usage():
    from source_phong_addon import cli

    with pytest.raises(SystemExit) as exc:
        cli.main(["report", "--out", "/tmp/x", "--materials", "-1"])
    assert exc.value.code == 2
