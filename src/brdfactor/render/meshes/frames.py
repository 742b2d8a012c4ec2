r"""Vertex normals and tangent frames of triangle meshes, and mesh validation.

Normals
-------
Area-weighted vertex normals: :math:`n_v = \mathrm{normalize}\big(\sum_{f \ni v} (p_1 - p_0) \times (p_2 - p_0)\big)`
(the cross product's length is twice the triangle's area, so larger faces weigh
more). A vertex whose faces are all degenerate gets the fallback normal ``+y``.

Tangents from UVs (Lengyel's method)
------------------------------------
E. Lengyel, "Computing Tangent Space Basis Vectors for an Arbitrary Mesh", 2001.
Per triangle with edges :math:`e_1 = p_1 - p_0`, :math:`e_2 = p_2 - p_0` and UV
deltas :math:`(\Delta u_1, \Delta v_1), (\Delta u_2, \Delta v_2)`:

.. math:: \frac{\partial p}{\partial u} = \frac{e_1 \Delta v_2 - e_2 \Delta v_1}
          {\Delta u_1 \Delta v_2 - \Delta u_2 \Delta v_1}

summed over the triangles of each vertex, then Gram–Schmidt against the normal,
:math:`t = \mathrm{normalize}(T - (n \cdot T)\, n)`. Triangles with a degenerate UV
map (zero determinant) contribute nothing; vertices left without a usable tangent
get the procedural field below.

Procedural tangent field (no UVs)
---------------------------------
The tangent of the latitude circles around the fixed axis :math:`a = +y` (the
"up" axis of every built-in mesh and of the loaders' convention):

.. math:: t = \mathrm{normalize}(a \times n)

— on the unit sphere this is exactly the UV sphere's :math:`\partial p / \partial \phi`
direction, so the field and the UV tangents of :func:`sphere` agree. It is singular
where :math:`n \parallel a` (the poles); where :math:`|n \cdot a| > 0.99` (within 8.1°
of a pole) the axis :math:`+x` is used instead, :math:`t = \mathrm{normalize}(x \times n)`.
The field is therefore discontinuous on the two cones :math:`|n_y| = 0.99`: an
anisotropic BRDF (e.g. satin) shows a seam there, which is unavoidable — every
tangent field on a sphere has a singularity (hairy-ball theorem).
"""
from __future__ import annotations

import numpy as np

from ...errors import FileFormatError
from ..mesh import Mesh

#: the procedural tangent field's axis, its polar fallback axis, and the switch threshold
TANGENT_AXIS = np.array([0.0, 1.0, 0.0])
POLE_AXIS = np.array([1.0, 0.0, 0.0])
POLE_COS = 0.99


def _normalize_rows(v: np.ndarray, eps: float = 0.0):
    """Normalise rows; returns (unit rows, ok mask) where ok = length > eps (others untouched)."""
    n = np.linalg.norm(v, axis=1)
    ok = n > eps
    out = v.copy()
    out[ok] /= n[ok, None]
    return out, ok


def face_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unnormalised face normals :math:`(p_1 - p_0) \\times (p_2 - p_0)`, ``(F, 3)`` float64
    (length = twice the area)."""
    p = np.asarray(positions, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    return np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])


def _accumulate(values: np.ndarray, faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Sum a per-face (F, 3) quantity onto the three vertices of each face -> (V, 3)."""
    out = np.zeros((n_vertices, 3))
    idx = np.asarray(faces, dtype=np.int64)
    for c in range(3):
        for k in range(3):
            out[:, c] += np.bincount(idx[:, k], weights=values[:, c], minlength=n_vertices)
    return out


def vertex_normals(positions: np.ndarray, faces: np.ndarray, weld: bool = False) -> np.ndarray:
    """Area-weighted unit vertex normals ``(V, 3)`` float64.

    Parameters
    ----------
    weld : bool
        Accumulate over vertices at identical positions (so duplicated seam vertices,
        e.g. of a UV sphere or of adjacent Bézier patches, get the same smooth normal).
    """
    p = np.asarray(positions, dtype=np.float64)
    fn = face_normals(p, faces)
    if weld:
        _, inv = np.unique(p, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        acc = _accumulate(fn, inv[np.asarray(faces, dtype=np.int64)], int(inv.max()) + 1)[inv]
    else:
        acc = _accumulate(fn, faces, p.shape[0])
    n, ok = _normalize_rows(acc, 1e-300)
    n[~ok] = TANGENT_AXIS
    return n


def procedural_tangents(normals: np.ndarray) -> np.ndarray:
    """The documented latitude-circle tangent field, ``(V, 3)`` unit, ⟂ normals.

    :math:`t = \\mathrm{normalize}(a \\times n)`, :math:`a = +y`; near the poles
    (:math:`|n_y| > 0.99`) :math:`a = +x`. See the module docstring.
    """
    n = np.asarray(normals, dtype=np.float64)
    polar = np.abs(n @ TANGENT_AXIS) > POLE_COS
    axis = np.where(polar[:, None], POLE_AXIS, TANGENT_AXIS)
    t, ok = _normalize_rows(np.cross(axis, n), 1e-12)
    if not ok.all():  # only for a zero normal; any unit vector will do then
        t[~ok] = POLE_AXIS
    return t


def gram_schmidt(tangents: np.ndarray, normals: np.ndarray):
    """Orthogonalise tangents against unit normals and normalise: ``(t, ok)``; ok False
    where the tangent was (nearly) parallel to the normal or zero."""
    t = np.asarray(tangents, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    t = t - np.einsum("ij,ij->i", t, n)[:, None] * n
    return _normalize_rows(t, 1e-12)


def uv_tangents(positions, normals, uvs, faces) -> np.ndarray:
    """Tangents along :math:`\\partial p/\\partial u` (Lengyel 2001), ``(V, 3)`` unit, ⟂ normals.

    Vertices with no usable UV derivative get :func:`procedural_tangents`.
    """
    p = np.asarray(positions, dtype=np.float64)
    uv = np.asarray(uvs, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    e1 = p[f[:, 1]] - p[f[:, 0]]
    e2 = p[f[:, 2]] - p[f[:, 0]]
    d1 = uv[f[:, 1]] - uv[f[:, 0]]
    d2 = uv[f[:, 2]] - uv[f[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    good = np.abs(det) > 1e-20
    r = np.zeros_like(det)
    r[good] = 1.0 / det[good]
    dpdu = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r[:, None]
    t, ok = gram_schmidt(_accumulate(dpdu, f, p.shape[0]), normals)
    if not ok.all():
        t[~ok] = procedural_tangents(np.asarray(normals, dtype=np.float64)[~ok])
    return t


def validate(positions, faces, where: str = "mesh"):
    """Check a mesh whole; return ``(positions float64 (V,3), faces int64 (F,3))``.

    Raises
    ------
    FileFormatError
        Naming *where* and the problem: no faces, non-triangles, indices out of
        range, NaN/inf positions, or all triangles degenerate (zero area).
    """
    p = np.asarray(positions, dtype=np.float64)
    f = np.asarray(faces)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0:
        raise FileFormatError(where, f"no vertices (positions have shape {p.shape})")
    if f.size == 0:
        raise FileFormatError(where, "mesh has no faces")
    if f.ndim != 2 or f.shape[1] != 3:
        raise FileFormatError(where, f"faces are not triangles (shape {f.shape}) after triangulation")
    if not np.issubdtype(f.dtype, np.integer):
        raise FileFormatError(where, f"face indices are not integers ({f.dtype})")
    f = f.astype(np.int64)
    if f.min() < 0 or f.max() >= p.shape[0]:
        raise FileFormatError(where, f"face indices out of range [0, {p.shape[0]}) "
                                     f"(min {f.min()}, max {f.max()})")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        raise FileFormatError(where, f"{int(bad.sum())} vertices have NaN or inf coordinates")
    area = np.linalg.norm(face_normals(p, f), axis=1)
    scale = float(np.ptp(p, axis=0).max())
    if scale == 0 or not (area > 1e-14 * scale * scale).any():
        raise FileFormatError(where, f"degenerate mesh: all {f.shape[0]} triangles have zero area")
    return p, f


def make_mesh(positions, faces, normals=None, uvs=None, name: str = "mesh", *,
              weld_normals: bool = False, where: str | None = None):
    """Validate and complete a mesh: normals (computed when ``None``), tangents
    (from ``uvs`` when given, else the procedural field), float32/uint32 arrays.

    Parameters
    ----------
    positions : (V, 3) array
    faces : (F, 3) int array, counter-clockwise seen from outside
    normals : (V, 3) array or None
        Used when given (normalised; rows that are zero or non-finite are recomputed).
    uvs : (V, 2) array or None
    weld_normals : bool
        Compute normals across duplicated seam vertices (see :func:`vertex_normals`).

    Returns
    -------
    brdfactor.render.mesh.Mesh
    """
    where = where or name
    p, f = validate(positions, faces, where)
    if normals is None:
        n = vertex_normals(p, f, weld=weld_normals)
    else:
        n = np.asarray(normals, dtype=np.float64)
        if n.shape != p.shape:
            raise FileFormatError(where, f"normals have shape {n.shape}, positions {p.shape}")
        n = np.where(np.isfinite(n), n, 0.0)
        n, ok = _normalize_rows(n, 1e-12)
        if not ok.all():
            n[~ok] = vertex_normals(p, f, weld=weld_normals)[~ok]
    if uvs is not None:
        uv = np.asarray(uvs, dtype=np.float64)
        if uv.shape != (p.shape[0], 2):
            raise FileFormatError(where, f"UVs have shape {uv.shape}, expected ({p.shape[0]}, 2)")
        if not np.isfinite(uv).all():
            raise FileFormatError(where, "UVs have NaN or inf values")
        t = uv_tangents(p, n, uv, f)
    else:
        uv = None
        t = procedural_tangents(n)
    # re-orthonormalise in float32 so the stored frame is unit and orthogonal to ~1e-7
    n32 = n.astype(np.float32)
    n32 /= np.linalg.norm(n32, axis=1, keepdims=True)
    t32, _ = gram_schmidt(t, n32.astype(np.float64))
    return Mesh(positions=p.astype(np.float32), normals=n32, tangents=t32.astype(np.float32),
                faces=f.astype(np.uint32), uvs=None if uv is None else uv.astype(np.float32),
                name=name)
