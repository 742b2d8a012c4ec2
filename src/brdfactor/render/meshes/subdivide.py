r"""Refining meshes without changing their shape: midpoint subdivision and
longest-edge bisection (to reach a target triangle count, e.g. the 43k-triangle
Venus to ~90k for the render benchmark).

New vertices sit at edge midpoints (the surface is unchanged); their normals are the
normalised mean of the two end normals (so smooth shading is kept), their UVs the
mean UV; tangents are then recomputed (from UVs when present).
Vertices that share a position but not an index (UV seams) get coincident midpoints,
so no crack opens.
"""
from __future__ import annotations

import numpy as np

from ...errors import InputError
from .frames import make_mesh


def _edges(faces: np.ndarray):
    """Unique undirected edges: ``(edges (E, 2), inverse (F*3,))`` for the face edges
    (k, k+1 mod 3) in face-major order."""
    fe = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    return _unique_pairs(np.sort(fe, axis=1))


def _unique_pairs(pairs: np.ndarray):
    """``np.unique(pairs, axis=0, return_inverse=True)`` for non-negative integer pairs,
    through one int64 key per row (same order and result, several times faster)."""
    pairs = np.asarray(pairs, dtype=np.int64)
    if pairs.size == 0:
        return pairs.reshape(0, 2), np.zeros(0, dtype=np.int64)
    base = int(pairs.max()) + 1
    keys, inv = np.unique(pairs[:, 0] * base + pairs[:, 1], return_inverse=True)
    return np.stack([keys // base, keys % base], axis=1), inv.reshape(-1)


def _midpoints(mesh, edges):
    p = mesh.positions.astype(np.float64)
    n = mesh.normals.astype(np.float64)
    mp = 0.5 * (p[edges[:, 0]] + p[edges[:, 1]])
    mn = n[edges[:, 0]] + n[edges[:, 1]]
    ln = np.linalg.norm(mn, axis=1, keepdims=True)
    mn = np.where(ln > 1e-12, mn / np.maximum(ln, 1e-300), n[edges[:, 0]])
    muv = None if mesh.uvs is None else 0.5 * (mesh.uvs[edges[:, 0]] + mesh.uvs[edges[:, 1]])
    return mp, mn, muv


def _assemble(mesh, faces, mp, mn, muv, name):
    p = np.concatenate([mesh.positions.astype(np.float64), mp])
    n = np.concatenate([mesh.normals.astype(np.float64), mn])
    uv = None if muv is None else np.concatenate([mesh.uvs.astype(np.float64), muv])
    return make_mesh(p, faces, n, uv, name=name)


def midpoint_subdivide(mesh):
    """One step of midpoint (1-to-4) subdivision: ``4·F`` triangles."""
    f = mesh.faces.astype(np.int64)
    edges, inv = _edges(f)
    V = mesh.positions.shape[0]
    m = (V + inv).reshape(-1, 3)  # midpoint of edges (0,1), (1,2), (2,0) of each face
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    ab, bc, ca = m[:, 0], m[:, 1], m[:, 2]
    faces = np.concatenate([np.stack(t, 1) for t in
                            ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    return _assemble(mesh, faces, *_midpoints(mesh, edges), name=mesh.name)


def bisect_longest(mesh, target: int):
    """Longest-edge bisection until the mesh has at least *target* triangles.

    Each pass splits a greedy matching of the longest edges (no triangle split twice
    in a pass; edges of more than two triangles are never split), each split turning
    its one or two triangles into two or four, so there are no T-junctions. Edges are
    matched by *position* (welded), so both sides of a seam of duplicated vertices are
    split together and no crack opens.
    """
    while mesh.n_triangles < target:
        f = mesh.faces.astype(np.int64)
        p = mesh.positions.astype(np.float64)
        _, weld = np.unique(p, axis=0, return_inverse=True)
        fw = weld.reshape(-1)[f]
        edges, inv = _edges(fw)
        E = edges.shape[0]
        order_fe = np.argsort(inv, kind="stable")           # face-edge slots grouped by edge
        count = np.bincount(inv, minlength=E)
        start = np.concatenate([[0], np.cumsum(count)[:-1]])
        first = order_fe[start]
        second = np.where(count >= 2, order_fe[np.minimum(start + 1, len(order_fe) - 1)], -1)
        fi0, k0 = first // 3, first % 3
        length = np.linalg.norm(p[f[fi0, k0]] - p[f[fi0, (k0 + 1) % 3]], axis=1)
        used = np.zeros(f.shape[0], dtype=bool)
        chosen, need = [], target - mesh.n_triangles
        for e in np.argsort(-length, kind="stable"):
            if count[e] > 2:
                continue
            f1 = first[e] // 3
            f2 = second[e] // 3 if second[e] >= 0 else -1
            if used[f1] or (f2 >= 0 and used[f2]):
                continue
            used[f1] = True
            if f2 >= 0:
                used[f2] = True
            chosen.append(e)
            need -= 2 if f2 >= 0 else 1
            if need <= 0:
                break
        if not chosen:
            raise InputError(f"{mesh.name}: no edge can be split further")
        chosen = np.asarray(chosen)
        slots = np.concatenate([first[chosen], second[chosen][second[chosen] >= 0]])
        fi, k = slots // 3, slots % 3
        x0 = f[fi, k]
        x1 = f[fi, (k + 1) % 3]
        x2 = f[fi, (k + 2) % 3]
        split, m = _unique_pairs(np.sort(np.stack([x0, x1], 1), axis=1))
        m = mesh.positions.shape[0] + m.reshape(-1)
        keep = np.ones(f.shape[0], dtype=bool)
        keep[fi] = False
        faces = np.concatenate([f[keep], np.stack([x0, m, x2], 1), np.stack([m, x1, x2], 1)])
        mesh = _assemble(mesh, faces, *_midpoints(mesh, split), name=mesh.name)
    return mesh


def subdivide(mesh, n: int = 1, *, target: int | None = None):
    """Refine *mesh*: ``n`` midpoint subdivisions (``4ⁿ·F`` triangles), or, with
    *target*, longest-edge bisection to at least *target* triangles."""
    if target is not None:
        return bisect_longest(mesh, int(target))
    for _ in range(int(n)):
        mesh = midpoint_subdivide(mesh)
    return mesh
