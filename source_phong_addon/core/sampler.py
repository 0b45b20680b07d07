"""Texture and cube sampling for the engine model: the bilinear filter the shader's samplers run,
prepared so a block of pixels is looked up with a few numpy gathers; scratch buffers; the
G-buffer block gather/scatter. Values are those of ``core.texture.sample`` (texel lerp in
float32 as stored, coordinates and weights in float64); only the speed differs.

Nothing here is an equation of spec §7; core/model.py holds those and calls this module for
"tex2D", "texCUBE" and the sRGB decode of the sampler (spec §2.14).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from .texture import Texture

FLT_MAX = float(np.finfo(np.float32).max)
TEXEL_MAX = 1e30  # texels are kept within ±1e30 so the float32 bilinear filter cannot overflow
Rows = tuple[np.ndarray, np.ndarray, np.ndarray]  # the v half of a lookup: top, bottom row offsets, weight

def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """spec §2.14: base textures are read through the sampler's sRGB decode (piecewise curve,
    spec Q5)."""
    return srgb_to_linear_in_place(np.array(c, dtype=np.float64))


def srgb_to_linear_in_place(c: np.ndarray) -> np.ndarray:
    """:func:`srgb_to_linear` of a float64 array, written over it."""
    linear = c / 12.92
    low = c <= 0.04045
    np.maximum(c, 0.04045, out=c)
    c += 0.055
    c /= 1.055
    np.power(c, 2.4, out=c)
    np.copyto(c, linear, where=low)
    return c



def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """spec §2.12: the framebuffer write's sRGB encode (for display; the model returns linear)."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.maximum(c, 0.0031308) ** (1.0 / 2.4) - 0.055)


def to_display(rgb: np.ndarray, linear_light_scale: float = 1.0) -> np.ndarray:
    """spec §7 step 12 without fog: sRGB of the LDR-clamped colour."""
    return linear_to_srgb(np.clip(np.asarray(rgb) * linear_light_scale, 0.0, 1.0))


def linear_texels(tex: Texture, frame: int = 0) -> np.ndarray:
    """One frame's texels (H, W, 4) float32 as the shader's filter sees them: an sRGB texture is
    decoded per texel, before filtering (spec §2.14, Q5 decided: D3D10-class hardware decodes
    each texel, then blends); alpha stays linear. Decoded in float64, stored float32 (rounding
    ~6e-8 relative, far below a texel's 1/255 step), kept within ±TEXEL_MAX."""
    image = np.asarray(tex.pixels[frame % tex.frames], dtype=np.float32)
    if tex.colour_space != "sRGB":
        return image
    rgb = np.clip(srgb_to_linear(image[..., :3]), -TEXEL_MAX, TEXEL_MAX)
    return np.concatenate([rgb.astype(np.float32), image[..., 3:]], axis=-1)


def finite_texture(tex: Texture) -> Texture:
    """NaN texels -> 0, others clamped to ±TEXEL_MAX (±inf included); a copy only when needed."""
    px = tex.pixels
    if np.isfinite(px).all() and np.abs(px).max(initial=0.0) <= TEXEL_MAX:
        return tex
    px = np.clip(np.nan_to_num(px, nan=0.0, posinf=TEXEL_MAX, neginf=-TEXEL_MAX), -TEXEL_MAX, TEXEL_MAX)
    return replace(tex, pixels=px.astype(np.float32))


class Scratch:
    """Buffers reused from block to block for a lookup's big temporaries: a fresh allocation of a
    few hundred KB is often fresh pages from the kernel (page faults), every block again."""

    def __init__(self) -> None:
        self._buffers: dict[tuple[object, ...], np.ndarray] = {}

    def get(self, key: tuple[object, ...], shape: tuple[int, ...], dtype: Any) -> np.ndarray:
        size = math.prod(shape)
        buf = self._buffers.get(key)
        if buf is None or buf.size < size:
            buf = self._buffers[key] = np.empty(size, dtype=dtype)
        return buf[:size].reshape(shape)


class Sampler:
    """``texture.sample`` (bilinear, texel centres at (i + 0.5)/size, repeat or clamp per the VTF
    flags, Blender UV with v up) prepared once per texture; same values, several times faster.

    Every texel the filter can start at is stored with its step to the right-hand neighbour,
    t[x] and t[x+1] - t[x] in float32, in two tables of one row per start texel: a bilinear
    lookup is then two row gathers from each (top and bottom) and the texel lerp
    t[x] + (t[x+1] - t[x]) * fx rounds exactly as when the neighbours are fetched one by one.
    Clamped axes get a copy of the edge texel on both sides, so the start index
    clip(x + 1, 0, w) needs no special case at the borders.

    Textures on the same lattice (size and clamp flags) read at the same UVs share one sampler
    (:meth:`shared`): their channels side by side in one row, so one coordinate computation and
    one set of gathers serve them all (random UVs make the gathers memory-bound: fewer, longer
    rows touch fewer cache lines); each texture's values are the same float32 numbers.
    """

    def __init__(self, tex: Texture, frame: int = 0, channels: int = 4, tables: bool = True) -> None:
        """``tables=False`` defers the tables to the first lookup (a texture only read through a
        shared sampler never needs its own)."""
        self._image = linear_texels(tex, frame)[..., :channels]
        self.h, self.w = int(self._image.shape[0]), int(self._image.shape[1])
        self.channels = channels
        self.clamp_s, self.clamp_t = tex.clamp_s, tex.clamp_t
        self.constant = self._image[0, 0].astype(np.float64) if self.h == self.w == 1 else None
        # start index j = clip(x + 1, 0, w) into [t0, t0 .. t(w-1), t(w-1)] when clamped, else x mod w
        self.row_w = self.w + 1 if self.clamp_s else self.w
        self.texels: np.ndarray | None = None
        self.steps: np.ndarray | None = None
        self.members: tuple[tuple[str, int, int], ...] = (("", 0, channels),)  # (role, first channel, channels)
        if tables:
            self._build()

    def _build(self) -> None:
        width = max(self.channels, 4)  # 16-byte rows: one of np.take's fast copies
        self.texels = np.zeros((self.h * self.row_w, width), dtype=np.float32)
        self.steps = np.zeros_like(self.texels)
        self._write(self.texels, self.steps, 0)

    def _write(self, texels: np.ndarray, steps: np.ndarray, first: int) -> None:
        """This texture's texels and steps into columns first.. of the tables."""
        img, channels = self._image, self.channels
        if self.clamp_s:  # a copy of the edge texel on both sides
            padded = np.concatenate([img[:, :1], img, img[:, -1:]], axis=1)
            left, right = padded[:, :-1], padded[:, 1:]
        else:  # the neighbour wraps
            left, right = img, np.roll(img, -1, axis=1)
        texels[:, first:first + channels] = left.reshape(-1, channels)
        steps[:, first:first + channels] = (right - left).reshape(-1, channels)

    def lattice(self) -> tuple[int, int, bool, bool] | None:
        """What decides the texel coordinates of a lookup; None for a constant."""
        return None if self.constant is not None else (self.h, self.w, bool(self.clamp_s), bool(self.clamp_t))

    @classmethod
    def shared(cls, samplers: Mapping[str, Sampler]) -> Sampler:
        """One sampler for several on the same :meth:`lattice`: their channels side by side."""
        first = next(iter(samplers.values()))
        if any(s.lattice() != first.lattice() or s.lattice() is None for s in samplers.values()):
            raise ValueError("shared sampler: the textures must be on one lattice")
        joint = copy.copy(first)
        members, start = [], 0
        for role, s in samplers.items():
            members.append((role, start, s.channels))
            start += s.channels
        joint.members = tuple(members)
        joint.channels = start
        # Written straight from the images: the members need no tables of their own.
        joint.texels = np.empty((first.h * first.row_w, start), dtype=np.float32)
        joint.steps = np.empty_like(joint.texels)
        for (_, at, _), s in zip(members, samplers.values(), strict=True):
            s._write(joint.texels, joint.steps, at)
        return joint

    @staticmethod
    def _wrap(i: np.ndarray, n: int, clamp: bool) -> np.ndarray:
        if clamp:
            return np.clip(i, 0, n - 1)
        return np.bitwise_and(i, n - 1) if n & (n - 1) == 0 else np.mod(i, n)

    def rows(self, v: np.ndarray) -> Rows | None:
        """The v half of a lookup (top and bottom row offsets, weight), to share between lookups
        at the same v (the phong warp's v = 1 - F is the same for every light); None for 1 row."""
        if self.h == 1 or self.constant is not None:
            return None
        # Reduce huge coordinates first (indices are int64).
        if not np.abs(v).max(initial=0.0) < 1e9:
            v = np.clip(v, -1.0, 2.0) if self.clamp_t else v - np.floor(v)
        y = 1.0 - v
        y *= self.h
        y -= 0.5
        y0 = np.floor(y)
        y -= y0
        fy = y.astype(np.float32)
        yi = y0.astype(np.int64)
        ya = self._wrap(yi, self.h, self.clamp_t)
        ya *= self.row_w
        yi += 1
        yb = self._wrap(yi, self.h, self.clamp_t)
        yb *= self.row_w
        return ya, yb, fy

    def columns(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The u half of a lookup: start texel index in a row, weight."""
        # Reduce huge coordinates first (a capped lobe can reach FLT_MAX; indices are int64).
        if not np.abs(u).max(initial=0.0) < 1e9:
            u = np.clip(u, -1.0, 2.0) if self.clamp_s else u - np.floor(u)
        x: np.ndarray = np.multiply(u, self.w)
        x -= 0.5
        x0 = np.floor(x)
        x -= x0
        fx = x.astype(np.float32)
        xi = x0.astype(np.int64)
        if self.clamp_s:
            xi += 1
            return np.clip(xi, 0, self.w, out=xi), fx
        return self._wrap(xi, self.w, False), fx

    def __call__(self, u: np.ndarray, v: np.ndarray | None = None,
                 rows: Rows | None = None,
                 offset: np.ndarray | int = 0, scratch: Scratch | None = None) -> np.ndarray:
        """Texels (channels, n) float32 at Blender UVs; ``rows`` from :meth:`rows` replaces ``v``;
        ``offset`` (table rows) picks an image among several stacked in one table (cube faces)."""
        if self.constant is not None:
            return np.broadcast_to(self.constant[:, None], (self.channels, np.shape(u)[0]))
        if self.texels is None:
            self._build()
        xj, fx = self.columns(u)
        if rows is None and self.h > 1:
            assert v is not None, "a 2-D texture needs v or rows"
            rows = self.rows(v)
        if np.ndim(offset) or offset:
            xj += offset
        n = xj.shape[0]
        if rows is None:  # a 1-row strip (light warps): one gather
            index = xj
        else:
            ya, yb, fy = rows
            index = np.empty(2 * n, dtype=np.int64)
            np.add(ya, xj, out=index[:n])
            np.add(yb, xj, out=index[n:])
        assert self.texels is not None and self.steps is not None  # built above
        # Gathered texel-major into reused buffers (np.take copies whole rows), lerped as long flat
        # arrays (each weight repeated per channel), made channel-major once at the end.
        width = self.texels.shape[1]
        scratch = scratch or Scratch()
        texel = scratch.get((id(self), "texel"), (index.shape[0], width), np.float32)
        step = scratch.get((id(self), "step"), (index.shape[0], width), np.float32)
        np.take(self.texels, index, axis=0, out=texel, mode="clip")  # indices are in range
        np.take(self.steps, index, axis=0, out=step, mode="clip")
        texel = texel.reshape(-1, n * width)
        step = step.reshape(-1, n * width)
        step *= np.repeat(fx, width)
        step += texel
        if rows is None:
            lerped = step[0]
        else:
            lerped = np.subtract(step[1], step[0], out=texel[0])
            lerped *= np.repeat(fy, width)
            lerped += step[0]
        return np.ascontiguousarray(lerped.reshape(n, width)[:, :self.channels].T)

    def lookup(self, uv: np.ndarray, scratch: Scratch | None = None) -> dict[str, np.ndarray]:
        """Each member's texels (channels, n) float32 at Blender UVs (n, 2)."""
        texels = self(uv[:, 0], uv[:, 1], scratch=scratch)
        return {role: texels[start:start + count] for role, start, count in self.members}


def constant_texels(default: Sequence[float], n: int) -> np.ndarray:
    """The stand-in of an unbound texture: ``default`` (4,) broadcast to (4, n) float64."""
    return np.broadcast_to(np.asarray(default, dtype=np.float64)[:, None], (4, n))


def shared_samplers(samplers: Mapping[str, Sampler]) -> list[Sampler]:
    """Samplers read at the same UVs, those on one lattice merged (one lookup serves them all)."""
    groups: dict[object, dict[str, Sampler]] = {}
    for role, s in samplers.items():
        key = s.lattice()
        groups.setdefault(key if key is not None else ("constant", role), {})[role] = s
    out = []
    for members in groups.values():
        if len(members) == 1:
            (role, s), = members.items()
            s = copy.copy(s)
            s.members = ((role, 0, s.channels),)
            out.append(s)
        else:
            out.append(Sampler.shared(members))
    return out


# Per face +X,-X,+Y,-Y,+Z,-Z: the sign of sc (-z, z, x, x, x, -x) and of tc (-y, -y, z, -z, -y, -y).
_SC_SIGN = np.array([-1.0, 1.0, 1.0, 1.0, 1.0, -1.0])
_TC_SIGN = np.array([-1.0, -1.0, 1.0, -1.0, -1.0, -1.0])


def cube_face_coordinates(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face index (+X,-X,+Y,-Y,+Z,-Z = 0..5) and D3D face coordinates (u right, v down, 0..1)
    of world directions, by the D3D/OpenGL cube map rule (major axis; sc/tc per face)."""
    x, y, z = (np.asarray(a, dtype=np.float64) for a in (x, y, z))
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    # Major axis; ties go to x over y and z, y over z (comparisons with NaN fail: z).
    xmaj = ax >= ay
    xmaj &= ax >= az
    ymaj = ay >= az
    ymaj &= ~xmaj
    zmaj = ~(xmaj | ymaj)
    major = np.where(xmaj, x, np.where(ymaj, y, z))
    face = ymaj.view(np.int8) * np.int8(2)
    face += zmaj.view(np.int8) * np.int8(4)
    face += ~(major >= 0.0)  # the - face (NaN included)
    face = face.astype(np.intp)  # an index: row offsets of large faces overflow small integers
    ma = np.abs(major, out=major)
    np.maximum(ma, 1e-300, out=ma)
    sc = np.where(xmaj, z, x)  # +-z on the x faces, +-x on the others
    sc *= np.take(_SC_SIGN, face)
    tc = np.where(ymaj, z, y)  # +-z on the y faces, -y on the others
    tc *= np.take(_TC_SIGN, face)
    for t in (sc, tc):
        t /= ma
        t += 1.0
        t *= 0.5
    return face, sc, tc


def prepare_cube(cube: Sequence[np.ndarray] | PreparedCube) -> PreparedCube:
    if isinstance(cube, PreparedCube):
        return cube
    faces = list(cube)
    if len(faces) != 6:
        raise ValueError(f"envmap cube: expected 6 faces (+X,-X,+Y,-Y,+Z,-Z), got {len(faces)}")
    samplers = []
    for i, img in enumerate(faces):
        img = np.asarray(img, dtype=np.float32)
        if img.ndim != 3 or img.shape[-1] not in (3, 4):
            raise ValueError(f"envmap face {i}: expected (H, W, 3|4), got {img.shape}")
        if img.shape[-1] == 3:
            img = np.concatenate([img, np.ones(img.shape[:2] + (1,), np.float32)], axis=-1)
        face = Texture(f"envmap face {i}", "envmap", "raw", img[None], clamp_s=True, clamp_t=True)
        samplers.append(Sampler(finite_texture(face), channels=3))
    return PreparedCube(samplers)


class PreparedCube:
    def __init__(self, samplers: list[Sampler]) -> None:
        self.samplers = samplers
        # Faces of one size share one table (face i at rows i * face_rows): one lookup for all.
        first = samplers[0]
        self.stacked: Sampler | None = None
        self.face_rows = first.h * first.row_w
        if first.constant is None and all(s.h == first.h and s.w == first.w for s in samplers):
            self.stacked = copy.copy(first)
            self.stacked.texels = np.concatenate([s.texels for s in samplers])
            self.stacked.steps = np.concatenate([s.steps for s in samplers])

    def __call__(self, i: int) -> Sampler:
        return self.samplers[i]


# six face images, a direction -> colour callable, or faces already prepared (prepare_cube)
EnvCube = Sequence[np.ndarray] | Callable[[np.ndarray], np.ndarray] | PreparedCube


def sample_cube(cube: EnvCube, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Linear RGB (3, n) of an envmap cube along directions (x, y, z).

    ``cube``: six face images (H, W, 3 or 4), linear, in +X,-X,+Y,-Y,+Z,-Z order, each with row 0
    at the top, oriented by the D3D cube map convention (:func:`cube_face_coordinates`), which is
    how the engine's texCUBE reads a VTF cube with the world-space (Z-up) R; bilinear inside a
    face, clamped at its edges (no seamless filtering). Or a callable (n, 3) -> (n, 3).
    """
    return np.asarray(sample_cube_texels(cube, x, y, z), dtype=np.float64)


def sample_cube_texels(cube: EnvCube, x: np.ndarray, y: np.ndarray, z: np.ndarray,
                 scratch: Scratch | None = None) -> np.ndarray:
    """:func:`sample_cube`, with the texels of prepared faces as filtered (float32)."""
    if callable(cube) and not isinstance(cube, PreparedCube):
        rgb = np.asarray(cube(np.stack([x, y, z], axis=-1)), dtype=np.float64)
        return np.nan_to_num(rgb[..., :3], nan=0.0, posinf=FLT_MAX, neginf=-FLT_MAX).T
    face_sampler = prepare_cube(cube)
    face, u, v = cube_face_coordinates(x, y, z)
    if face_sampler.stacked is not None:
        v = np.subtract(1.0, v, out=v)
        return face_sampler.stacked(u, v, offset=face * face_sampler.face_rows, scratch=scratch)
    out = np.zeros((3, x.shape[0]))
    for i in range(6):
        sel = np.nonzero(face == i)[0]
        if sel.size == 0:
            continue
        out[:, sel] = face_sampler(i)(u[sel], 1.0 - v[sel])
    return out


def envmap_from_textures(textures: Mapping[str, Texture]) -> list[np.ndarray] | None:
    tex = textures.get("envmap")
    if tex is None or tex.stand_in:
        return None
    cube_faces = getattr(tex, "cube_faces", None)  # VTF cubemaps: (frames, 6, H, W, 4), Source face order
    if cube_faces is not None:
        faces = np.asarray(cube_faces[0], dtype=np.float64)
    elif tex.frames >= 6:
        faces = tex.pixels[:6].astype(np.float64)
    else:
        return None
    if tex.colour_space == "sRGB":
        faces = np.concatenate([srgb_to_linear(faces[..., :3]), faces[..., 3:]], axis=-1)
    return list(faces)


# --- G-buffer blocks --------------------------------------------------------------------------------

Selection = slice | np.ndarray  # a block: a slice of every pixel, or the indices of covered ones


def blocks(covered: np.ndarray, chunk: int) -> tuple[bool, list[Selection]]:
    """Cache-sized blocks of the covered pixels of a flat mask: (every pixel covered, selections)."""
    if covered.all():
        return True, [slice(start, min(start + chunk, covered.size)) for start in range(0, covered.size, chunk)]
    index = np.nonzero(covered)[0]
    return False, [index[start:start + chunk] for start in range(0, index.size, chunk)]


def gather_rows(flat: np.ndarray, sel: Selection) -> np.ndarray:
    """Rows ``sel`` of an (n, k) array; a slice is a view, indices are np.take (whole rows, fast)."""
    return flat[sel] if isinstance(sel, slice) else np.take(flat, sel, axis=0)


def scatter_rows(full: np.ndarray, sel: Selection, part: np.ndarray | Sequence[np.ndarray], scratch: Scratch) -> None:
    """Write a (3, n) block (or its three rows) into rows ``sel`` of a flat (count, 3) float64 output.

    Component by component: a (3, n) -> (n, 3) copy in one go runs 3-element inner loops;
    scattered rows go as 24-byte items (np.put), much faster than fancy assignment."""
    if isinstance(sel, slice):
        for i in range(3):
            full[sel, i] = part[i]
        return
    staged = scratch.get(("rows out",), (len(sel), 3), np.float64)
    for i in range(3):
        staged[:, i] = part[i]
    np.put(full.view("V24").reshape(full.shape[0]), sel, staged.view("V24").reshape(len(sel)))
