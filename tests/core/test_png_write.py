"""core.png.write_png: the project's one PNG writer (figures, contact sheets), read back."""

from __future__ import annotations

import numpy as np
import pytest

from source_phong_addon.core.images import read_image
from source_phong_addon.core.png import png_size, to_bytes, write_png


def test_rgb_floats_are_written_opaque_and_read_back(tmp_path):
    k = np.random.default_rng(2).integers(0, 256, (6, 3, 3))
    path = write_png(tmp_path / "sub" / "a.png", k / 255.0)  # folders are made
    assert png_size(path.read_bytes()) == (3, 6)
    px, fmt = read_image(str(path))
    px = px.reshape(6, 3, 4)
    assert fmt == "PNG" and np.array_equal(to_bytes(px[..., :3]), k.astype(np.uint8))
    assert (to_bytes(px[..., 3]) == 255).all()


def test_floats_are_clamped_and_nan_is_black(tmp_path):
    path = write_png(tmp_path / "c.png", np.array([[[-1.0, 2.0, np.nan, 0.5]]]))
    px, _ = read_image(str(path))
    assert list(to_bytes(px.reshape(4))) == [0, 255, 0, 128]


@pytest.mark.parametrize("bad", [np.zeros((2, 2)), np.zeros((2, 2, 2))])
def test_bad_shapes_are_refused(tmp_path, bad):
    with pytest.raises(ValueError, match="write_png"):
        write_png(tmp_path / "x.png", bad)
