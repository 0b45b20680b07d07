"""harness/report_html.py on a small hand-made summary (no renders): the page's order, the
extreme suite's tiles, and the note that replaces the figures without matplotlib."""

from __future__ import annotations

from html.parser import HTMLParser

from source_phong_addon.harness.report_html import html_page, tile_class

SUMMARY = {
    "blender": "5.0.1", "resolution": 32, "quick": True, "platform": "test",
    "verdicts": [{"engine": "cycles", "mode": "source", "floor_rmse": 0.001, "p99": 0.0, "samples": 1,
                  "seconds": 0.05, "max_samples": 16, "bound": "max ≤ 2/255", "measured": "worst max 0.1",
                  "meets": True}],
    "figures": [], "figures_note": "figures not drawn: matplotlib is not installed; pip install x",
    "extremes": [
        {"case": "k=0.01", "engine": "cycles", "mode": "source", "verdict": "exact"},
        {"case": "k=0.01", "engine": "cycles", "mode": "blender", "verdict": "limit: no broader lobe <b>"},
        {"case": "k=0.01", "engine": "eevee", "mode": "blender", "verdict": "approximate: Lambert"},
        {"case": "light x1e+05", "engine": "eevee", "mode": "source", "verdict": "finite"},
        {"case": "light x1e+05", "engine": "eevee", "mode": "blender", "verdict": "FAIL: non-finite output"},
    ],
}
for _row in SUMMARY["extremes"]:
    _row.update(nan=0, inf=0, over_half=0, beauty_max=1.0)


class _Tiles(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.rows: list[list[list[tuple[str, str]]]] = []  # per row, per cell: (class, title) of its tiles
        self._in = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._in = a.get("id") == "extremes"
        elif self._in and tag == "tr":
            self.rows.append([])
        elif self._in and tag == "td":
            self.rows[-1].append([])
        elif self._in and tag == "span" and "tile" in a.get("class", ""):
            self.rows[-1][-1].append((a["class"].split()[1], a["title"]))

    def handle_endtag(self, tag):
        if tag == "table":
            self._in = False


def test_tile_classes():
    assert [tile_class(v) for v in ("exact", "approximate: x", "limit: y", "finite", "FAIL: z", "odd")] == [
        "exact", "approximate", "limit", "finite", "fail", "fail"]


def test_extreme_grid_one_row_per_case_one_column_per_engine(tmp_path):
    page = html_page(SUMMARY, tmp_path)
    tiles = _Tiles()
    tiles.feed(page)
    header, *rows = tiles.rows
    assert len(rows) == 2  # the cases, in order; first cell the case name (no tiles)
    k, light = rows
    assert k[1] == [("exact", "exact"), ("limit", "limit: no broader lobe <b>")]  # Cycles: both modes
    assert k[2] == [("approximate", "approximate: Lambert")]  # EEVEE ran Blender-lit only
    assert light[1] == [] and light[2] == [("finite", "finite"), ("fail", "FAIL: non-finite output")]


def test_page_order_and_the_note_without_figures(tmp_path):
    page = html_page(SUMMARY, tmp_path)
    assert "<img" not in page
    assert page.index('id="verdicts"') < page.index(SUMMARY["figures_note"]) < page.index('id="extremes"')
    assert "<b>" not in page  # verdict text is escaped
