r"""Loading triangle meshes from files (OBJ, PLY, STL, OFF, glTF/GLB) through trimesh.

Whatever the file holds becomes one triangle mesh: all mesh geometry of a scene is
concatenated with its node transforms applied (normals by the inverse transpose;
mirroring transforms flip the winding); polygons are triangulated by trimesh.

* **Normals**: the file's vertex normals when it has them (OBJ ``vn``, PLY
  ``nx ny nz``, glTF ``NORMAL``), else area-weighted vertex normals
  (:func:`~.frames.vertex_normals`).
* **Winding**: made counter-clockwise seen from outside. With file normals, faces are
  flipped if their geometric normals disagree with the file's normals on average;
  without, if the mesh's signed volume :math:`\frac16\sum p_0 \cdot (p_1 \times p_2)` is
  negative (exact for closed meshes, a good guess for nearly closed scans).
* **Tangents**: from UVs when the file has them, else the procedural field
  (:mod:`.frames`).
* ``normalize=True`` moves the bounding-box centre to the origin and scales the
  mesh so its farthest vertex is at distance 1 (it fits the unit sphere).
* Unreferenced vertices are dropped.

Bad files raise :class:`~brdfactor.errors.FileFormatError` naming the file and the
problem (unreadable, no triangles, NaN coordinates, indices out of range, all
triangles degenerate, binary data in a text format, over
:data:`~.limits.MAX_TRIANGLES` triangles or :data:`~.limits.MAX_FILE_BYTES` bytes).
Text formats (OBJ, OFF, glTF JSON) must be UTF-8 (or ASCII) text: that is checked
before trimesh sees the file, so garbage gets a plain message rather than one about
trimesh's optional character-set detection.
"""
from __future__ import annotations

import codecs
import os
import warnings
from pathlib import Path

import numpy as np

from ..._optional import require
from ...errors import FileFormatError
from .frames import face_normals, make_mesh, validate
from .limits import MAX_FILE_BYTES, MAX_TRIANGLES

#: extensions of text formats (a STL or PLY file may be text or binary)
TEXT_EXTENSIONS = (".obj", ".off", ".gltf")
#: the largest coordinate accepted (products of coordinates must stay finite)
MAX_COORDINATE = 1e30

#: extensions trimesh reads for us
EXTENSIONS = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")


def _file_normals(g):
    """The vertex normals stored in the file, or None (trimesh keeps loaded normals in
    its cache and would otherwise compute them on access)."""
    try:
        cache = g._cache
        if "vertex_normals" in cache:
            n = np.asarray(g.vertex_normals, dtype=np.float64)
            if n.shape == g.vertices.shape:
                return n
    except Exception:  # trimesh internals changed: compute our own normals
        return None
    return None


def _file_uvs(g):
    uv = getattr(getattr(g, "visual", None), "uv", None)
    if uv is None:
        return None
    uv = np.asarray(uv, dtype=np.float64)
    return uv if uv.shape == (g.vertices.shape[0], 2) else None


def load_mesh(path: str | os.PathLike, *, normalize: bool = True, name: str | None = None):
    """Load a mesh file as one :class:`~brdfactor.render.mesh.Mesh`.

    Parameters
    ----------
    path : str or PathLike
        OBJ, PLY, STL, OFF, glTF or GLB file.
    normalize : bool
        Centre at the origin and scale into the unit sphere.
    name : str, optional
        Mesh name (default: the file's stem).
    """
    path = Path(path)
    _check_path(path)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")  # trimesh and numpy warn about odd input; we raise instead
        return _load(path, normalize, name)


def _load(path: Path, normalize: bool, name):
    p, f, n, uv = _merge_parts(path, _read_parts(path))
    if f.shape[0] > MAX_TRIANGLES:
        raise FileFormatError(path, f"{f.shape[0]:,} triangles; the limit is {MAX_TRIANGLES:,}")
    p, f = validate(p, f, str(path))
    big = float(np.abs(p).max())
    if big > MAX_COORDINATE:
        raise FileFormatError(path, f"coordinates up to {big:.3g}; they must be within ±{MAX_COORDINATE:g}")
    p, f, n, uv = _drop_unreferenced(p, f, n, uv)
    f = _outward_winding(p, f, n)
    if normalize:
        p = p - 0.5 * (p.min(axis=0) + p.max(axis=0))
        p = p / np.linalg.norm(p, axis=1).max()
    return make_mesh(p, f, n, uv, name=name or path.stem, where=str(path))


def _check_path(path: Path):
    """The file exists, is a regular readable file of a supported kind and size, and
    (text formats) is text."""
    try:
        is_file, exists = path.is_file(), path.exists()
    except (OSError, ValueError) as exc:  # name too long, NUL byte...
        raise FileFormatError(path, f"not a usable file name ({getattr(exc, 'strerror', None) or exc})") from None
    if not is_file:
        raise FileFormatError(path, "no such file" if not exists else "not a file")
    if path.suffix.lower() not in EXTENSIONS:
        raise FileFormatError(path, f"unsupported mesh format {path.suffix!r} "
                                    f"(supported: {', '.join(EXTENSIONS)})")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise FileFormatError(path, f"{size / 2 ** 30:.1f} GB; mesh files are limited to "
                                    f"{MAX_FILE_BYTES / 2 ** 30:.0f} GB")
    if path.suffix.lower() in TEXT_EXTENSIONS:
        _check_text(path)


def _check_text(path: Path, chunk: int = 1 << 20):
    """A text-format mesh file must be UTF-8 text (checked chunk by chunk, bounded memory)."""
    fmt = path.suffix.lower().lstrip(".").upper()
    decoder = codecs.getincrementaldecoder("utf-8")()
    offset = 0
    try:
        with open(path, "rb") as fh:
            while block := fh.read(chunk):
                nul = block.find(b"\0")
                if nul >= 0:
                    raise FileFormatError(path, f"binary data (a NUL byte at offset {offset + nul}), "
                                                f"but {fmt} files are text: not a mesh file")
                decoder.decode(block)
                offset += len(block)
            decoder.decode(b"", final=True)
    except UnicodeDecodeError as exc:
        raise FileFormatError(path, f"byte {offset + exc.start} is not UTF-8 text, but {fmt} files are "
                                    f"text: binary or wrongly encoded data, not a mesh file") from None
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror or exc})") from None


def _read_parts(path: Path) -> list:
    """``[(transform (4, 4), trimesh.Trimesh), ...]``: the non-empty triangle meshes of
    the file's scene with their node transforms."""
    trimesh = require("trimesh", "loading meshes")
    try:
        scene = trimesh.load(str(path), force="scene", process=False)
    except Exception as exc:  # trimesh raises many kinds on bad input
        raise FileFormatError(path, _reader_problem(path, exc)) from None
    parts = []
    try:
        nodes = scene.graph.nodes_geometry
    except Exception as exc:
        raise FileFormatError(path, _reader_problem(path, exc)) from None
    for node in nodes:
        transform, geom_name = scene.graph[node]
        g = scene.geometry.get(geom_name)
        if not isinstance(g, trimesh.Trimesh) or len(g.faces) == 0:
            continue
        parts.append((np.asarray(transform, dtype=np.float64), g))
    if not parts:
        raise FileFormatError(path, "no triangles in the file")
    return parts


def _reader_problem(path: Path, exc: Exception) -> str:
    """A user's words for an exception of trimesh's readers on a damaged file."""
    fmt = path.suffix.lower().lstrip(".").upper()
    if isinstance(exc, ImportError):  # e.g. charset detection of non-UTF-8 bytes
        why = "binary or non-UTF-8 data where text was expected"
    elif isinstance(exc, FileNotFoundError):
        why = f"it refers to a missing file ({exc.filename or exc})" if fmt == "GLTF" else "a part is missing"
    elif isinstance(exc, (KeyError, IndexError)):
        why = f"truncated or inconsistent data ({type(exc).__name__} {exc})"
    elif isinstance(exc, MemoryError):
        why = "its header declares more data than can be held"
    else:
        why = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
    return f"cannot read as a {fmt} mesh: {why}"


def _merge_parts(path: Path, parts: list):
    """One ``(positions, faces, normals or None, uvs or None)`` from the transformed
    parts (normals by the inverse transpose, mirrored parts' winding flipped); normals
    and UVs only when every part has them."""
    pos, nrm, uvs, faces, offset = [], [], [], [], 0
    have_n = all(_file_normals(g) is not None for _, g in parts)
    have_uv = all(_file_uvs(g) is not None for _, g in parts)
    for M, g in parts:
        f = np.asarray(g.faces)
        if f.ndim != 2 or f.shape[1] != 3:
            raise FileFormatError(path, f"faces are not triangles (shape {f.shape})")
        R, t = M[:3, :3], M[:3, 3]
        p = np.asarray(g.vertices, dtype=np.float64) @ R.T + t
        if np.linalg.det(R) < 0:
            f = f[:, ::-1]
        pos.append(p)
        faces.append(f.astype(np.int64) + offset)
        if have_n:
            nrm.append(_file_normals(g) @ np.linalg.inv(R))  # (R^-T n) as rows
        if have_uv:
            uvs.append(_file_uvs(g))
        offset += p.shape[0]
    return (np.concatenate(pos), np.concatenate(faces), np.concatenate(nrm) if have_n else None,
            np.concatenate(uvs) if have_uv else None)


def _drop_unreferenced(p, f, n, uv):
    """The mesh without the vertices no face uses."""
    used = np.zeros(p.shape[0], dtype=bool)
    used[f.ravel()] = True
    if not used.all():
        remap = np.cumsum(used) - 1
        p, f = p[used], remap[f]
        n = None if n is None else n[used]
        uv = None if uv is None else uv[used]
    return p, f, n, uv


def _outward_winding(p, f, n):
    """*f*, flipped if needed to wind counter-clockwise seen from outside (module docstring)."""
    fn = face_normals(p, f)
    if n is not None:
        nn = np.where(np.isfinite(n), n, 0.0)
        flip = np.einsum("ij,ij->", fn, nn[f].sum(axis=1)) < 0
    else:
        c = p - 0.5 * (p.min(axis=0) + p.max(axis=0))
        flip = np.einsum("ij,ij->", c[f[:, 0]], np.cross(c[f[:, 1]], c[f[:, 2]])) < 0
    return f[:, ::-1].copy() if flip else f
