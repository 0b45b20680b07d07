"""'VTF-derived' images (TGA, PNG, DDS, EXR, TIFF) through OpenImageIO, as the same ``Texture``.

The meaning is that of a VTF: float32 RGBA, row 0 at the top, alpha *unpremultiplied*, 8- and
16-bit integer data normalised to 0..1, float data (EXR, float TIFF) kept as is. Missing
channels follow the VTF formats: grey fills R, G and B; alpha defaults to 1.

OpenImageIO comes from ``core.oiio.openimageio()`` (Blender's bundled copy, or the PyPI wheel
in the 4.2 venv). Files are read with ``oiio:UnassociatedAlpha`` so PNG/TGA/TIFF alpha is not
premultiplied on the way in; DDS data is straight as stored; formats whose alpha is associated
(EXR by definition, TIFFs that say so) are unpremultiplied after reading (colour / alpha where
alpha > 0; colour under alpha 0 is lost in such files).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from . import vtf
from .errors import SourcePhongError
from .oiio import openimageio
from .params import ColourSpace
from .texture import Texture

__all__ = ["IMAGE_EXTENSIONS", "ImageError", "load_texture", "read_image"]

# The order is the search precedence after the VTF (see core/textures.py).
IMAGE_EXTENSIONS = (".tga", ".png", ".dds", ".exr", ".tif", ".tiff")


class ImageError(SourcePhongError):
    """An image that cannot be read; names the file and the reason."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"cannot read image: {reason}", path)
        self.reason = reason


def _read_file(oiio, path: str) -> tuple[np.ndarray, str]:
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    buf = oiio.ImageBuf(path, 0, 0, config)
    spec = buf.spec()  # reads the header; errors surface here
    if buf.has_error:
        raise ImageError(path, buf.geterror())
    fmt = str(buf.file_format_name or "image").upper()
    if spec.width <= 0 or spec.height <= 0 or spec.nchannels <= 0:
        raise ImageError(path, f"empty image {spec.width}x{spec.height}x{spec.nchannels}")
    if spec.width > 16384 or spec.height > 16384:
        raise ImageError(path, f"image size {spec.width}x{spec.height} is outside 1..16384")
    # OpenImageIO's float copy (nchannels floats a pixel) and our RGBA: both before reading pixels
    need = spec.width * spec.height * (spec.nchannels * 4 + 16)
    if need > vtf.MAX_DECODED_BYTES:  # the same budget as a VTF's (read at call time)
        raise ImageError(
            path, f"decoding {spec.width}x{spec.height}x{spec.nchannels} needs {need} bytes, more than the limit "
            f"of {vtf.MAX_DECODED_BYTES >> 20} MiB",
        )
    alpha = spec.alpha_channel
    # With the hint, PNG/TGA/TIFF readers keep straight alpha (and say so); DDS data is straight
    # as stored; EXR, and TIFFs without the attribute, hold associated alpha.
    fmt_name = str(buf.file_format_name or "").lower()
    associated = spec.nchannels in (2, 4) and (
        fmt_name == "openexr" or (fmt_name == "tiff" and not spec.get_int_attribute("oiio:UnassociatedAlpha", 0))
    )
    px = buf.get_pixels(oiio.FLOAT)
    if buf.has_error or px is None:
        raise ImageError(path, buf.geterror() or "no pixels")
    px = np.asarray(px, np.float32).reshape(spec.height, spec.width, spec.nchannels)
    out = np.empty((1, spec.height, spec.width, 4), np.float32)
    rgba = out[0]
    n = spec.nchannels
    if n <= 2:  # grey (+ alpha): like I8 / IA88
        rgba[..., :3] = px[..., :1]
    else:
        rgba[..., :3] = px[..., :3]
    a_idx = alpha if alpha >= 0 else (1 if n == 2 else 3 if n >= 4 else -1)
    rgba[..., 3] = px[..., a_idx] if a_idx >= 0 else 1.0
    if associated:
        a = rgba[..., 3:4]
        np.divide(rgba[..., :3], a, out=rgba[..., :3], where=a > 0)
    return out, fmt


def read_image(path: str | Path, data: bytes | None = None) -> tuple[np.ndarray, str]:
    """Decode an image file (or its ``data``, e.g. from a VPK) to float32 (1, H, W, 4) RGBA.

    Returns (pixels, format name as OpenImageIO calls it, upper case: "PNG", "TARGA", ...).
    """
    path = str(path)
    oiio = openimageio()
    if oiio is None:
        raise ImageError(path, "OpenImageIO is not available")
    if data is None:
        return _read_file(oiio, path)
    # OpenImageIO's Python API reads files; in-archive images go through a temporary copy.
    suffix = Path(path.split(":")[-1]).suffix or ".img"
    fd, tmp = tempfile.mkstemp(suffix=suffix)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        px, fmt = _read_file(oiio, tmp)
    except ImageError as exc:
        raise ImageError(path, exc.reason) from exc
    finally:
        os.unlink(tmp)
    return px, fmt


def load_texture(
    source_file: str, tex_path: str, role: str, colour_space: ColourSpace, data: bytes | None = None
) -> Texture:
    """A derived image as a ``Texture`` (loose images have no sampler flags: wrap, no sRGB flag)."""
    px, fmt = read_image(source_file, data)
    return Texture(tex_path, role, colour_space, px, source_file=source_file, format=fmt)
