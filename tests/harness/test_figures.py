"""harness/figures.py: the report's figures, read through matplotlib's own objects (titles, axis
labels, legends, image data), and the contact sheet with and without labels. No renders."""

from __future__ import annotations

import numpy as np
import pytest

from source_phong_addon.core.images import read_image
from source_phong_addon.core.png import png_size
from source_phong_addon.harness import figures
from source_phong_addon.harness.compare import BOUND, to_8bit
from source_phong_addon.harness.contact_sheet import contact_sheet

SERIES = {
    "cycles/source": [{"samples": 1, "seconds": 0.05, "rmse": 0.001, "p99": 0.0},
                      {"samples": 4, "seconds": 0.12, "rmse": 0.002, "p99": 0.0}],
    "eevee/blender": [{"samples": 1, "seconds": 0.4, "rmse": 9.0, "p99": 30.0},
                      {"samples": 4, "seconds": 1.1, "rmse": 7.5, "p99": 25.0}],
    "cycles/sourceio": [{"samples": 1, "seconds": 0.03, "rmse": 25.0, "p99": 70.0}],
}


def test_error_vs_time_titles_axes_legend_and_bound():
    fig = figures.error_vs_time(SERIES)
    rmse, p99 = fig.axes
    assert [rmse.get_title(), p99.get_title()] == ["RMSE against render time",
                                                  "99th-percentile error against render time"]
    for ax, name in ((rmse, "RMSE"), (p99, "99th-percentile error")):
        assert ax.get_xscale() == ax.get_yscale() == "log"
        assert ax.get_xlabel() == "render time per image (s, wall-clock)"
        assert ax.get_ylabel() == f"{name} (8-bit sRGB levels)"
    legend = [t.get_text() for t in p99.get_legend().get_texts()]
    assert legend == ["Cycles · Source-exact", "EEVEE · Blender-lit", "Cycles · SourceIO's Principled",
                      "bound 2/255 (Source-exact, max)"]
    lines = {line.get_label(): line for line in p99.get_lines()}
    assert list(lines["bound 2/255 (Source-exact, max)"].get_ydata()) == [BOUND, BOUND]
    # a p99 of 0 cannot sit on a log axis: drawn at the stated floor; the rest as measured
    assert list(lines["Cycles · Source-exact"].get_ydata()) == [figures.LOG_FLOOR, figures.LOG_FLOOR]
    assert list(lines["EEVEE · Blender-lit"].get_xdata()) == [0.4, 1.1]
    assert list(lines["EEVEE · Blender-lit"].get_ydata()) == [30.0, 25.0]
    assert lines["EEVEE · Blender-lit"].get_linestyle() == "--"  # EEVEE dashed, Cycles solid


def test_specular_vs_exponent_one_line_per_configuration_and_the_bounds():
    rows = [{"engine": "cycles", "config": c, "k": k, "rel_rmse": e * k ** -0.5}
            for c, e in (("bsdf", 0.04), ("osl", 1e-6), ("plumber", 0.2)) for k in (16.0, 1.0, 150.0)]
    bounds = {"bsdf_median": 0.05, "bsdf_worst": 0.10, "osl_worst": 0.02}
    (ax,) = figures.specular_vs_exponent(rows, bounds).axes
    assert ax.get_title().startswith("Specular lobe error against exponent")
    assert ax.get_xlabel() == "Phong exponent k ($phongexponent)"
    assert ax.get_ylabel() == "specular RMSE / engine specular peak (%)"
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["Cycles · Blender-lit fitted GGX", "Cycles · Blender-lit OSL lobe",
                      "Cycles · Plumber's Principled", "fitted GGX median bound 5%", "fitted GGX worst bound 10%",
                      "OSL worst bound 2%"]
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert list(lines["Cycles · Blender-lit fitted GGX"].get_xdata()) == [1.0, 16.0, 150.0]  # sorted by k
    assert lines["Cycles · Blender-lit fitted GGX"].get_ydata()[1] == pytest.approx(100 * 0.04 / 4)
    assert list(lines["OSL worst bound 2%"].get_ydata()) == [2.0, 2.0]


def _images(n: int = 32):
    yy, xx = np.mgrid[:n, :n]
    mask = (yy - n / 2) ** 2 + (xx - n / 2) ** 2 < (n / 3) ** 2
    expected = np.where(mask[..., None], np.float64(0.25), 0.0) * np.ones(3)
    rendered = expected.copy()
    rendered[n // 2, n // 2] = (0.25, 0.3, 0.25)  # green brighter at the centre
    rendered[n // 2, n // 2 + 1] = (0.2, 0.25, 0.25)  # red darker beside it
    return rendered, expected, mask


def test_signed_difference_keeps_the_sign_of_the_largest_channel():
    rendered, expected, mask = _images()
    d = figures.signed_difference(rendered, expected, mask)
    a, b = to_8bit(rendered), to_8bit(expected)
    assert d[16, 16] == a[16, 16, 1] - b[16, 16, 1] > 0
    assert d[16, 17] == a[16, 17, 0] - b[16, 17, 0] < 0
    assert np.isnan(d[0, 0]) and np.count_nonzero(np.isfinite(d)) == mask.sum()
    assert np.count_nonzero(d[mask]) == 2


def test_triptych_is_labelled_with_a_diverging_colour_bar(tmp_path):
    images = _images()
    row = {"samples": 4, "seconds": 0.25, "resolution": 32, "max": 12.3, "rmse": 0.5, "p99": 0.0}
    title = figures.triptych_title("materials/models/alyx/alyx_face.vmt", "cycles", "blender", row)
    fig = figures.triptych(images, title)
    render, model, diff, bar = fig.axes
    assert fig.get_suptitle() == title
    for text in ("alyx_face.vmt", "Cycles", "Blender-lit", "4 samples", "0.25 s", "32 px", "max 12.3", "RMSE 0.5"):
        assert text in title, text
    assert [render.get_title(), model.get_title()] == ["render", "model (core.model)"]
    assert diff.get_title().startswith("render − model")
    assert bar.get_ylabel() == "8-bit sRGB levels"
    im = diff.images[0]
    assert im.get_cmap().name.startswith("RdBu")
    lo, hi = im.get_clim()
    peak = np.nanmax(np.abs(figures.signed_difference(*images)))
    assert lo == -hi and hi == max(2 * BOUND, np.ceil(peak))
    np.testing.assert_array_equal(np.asarray(im.get_array().filled(np.nan)), figures.signed_difference(*images))
    # each panel a whole multiple of the render's width, at least 256 px
    assert figures.panel_size(32) == 256 and figures.panel_size(96) == 288 and figures.panel_size(300) == 300
    size = figures.save(fig, tmp_path / "t.png")
    assert png_size((tmp_path / "t.png").read_bytes()) == (size["width"], size["height"])
    fig.canvas.draw()
    assert round(render.get_window_extent().width) == round(diff.get_window_extent().width) == 256


def test_contact_sheet_without_labels_packs_the_tiles_exactly(tmp_path):
    levels = np.arange(6, dtype=np.float64) * 40 / 255  # 8-bit exact: written and read back unchanged
    tiles = [np.full((5, 7, 3), v) for v in levels]
    path = contact_sheet(tiles, tmp_path / "s.png", columns=4, gap=2)
    assert png_size(path.read_bytes()) == (4 * (7 + 2) + 2, 2 * (5 + 2) + 2)
    px, fmt = read_image(str(path))
    assert fmt == "PNG"
    sheet = px[0] if px.ndim == 4 else px
    for i, v in enumerate(levels):
        r, c = divmod(i, 4)
        y, x = 2 + r * 7, 2 + c * 9
        np.testing.assert_array_equal(np.round(sheet[y:y + 5, x:x + 7, :3] * 255), np.round(v * 255))


def test_contact_sheet_labels_each_tile(tmp_path):
    tiles = [np.full((8, 8, 3), 0.5)] * 3
    labels = [f"m{i}.vmt\nmax {i}.5  RMSE 0.{i} (levels)" for i in range(3)]
    fig = figures.contact_sheet(tiles, labels, columns=2)
    assert [[t.get_text() for t in ax.texts] for ax in fig.axes] == [[label] for label in labels]
    path = contact_sheet(tiles, tmp_path / "s.png", columns=2, labels=labels)
    w, h = png_size(path.read_bytes())
    assert (w, h) == tuple(round(v * figures.DPI) for v in fig.get_size_inches())
    with pytest.raises(ValueError, match="2 labels for 3 tiles"):
        contact_sheet(tiles, tmp_path / "x.png", labels=labels[:2])
