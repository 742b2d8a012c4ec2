"""Meshes for rendering: loading, procedural meshes, tangent frames, subdivision.

:func:`get_mesh` resolves a spec:

* a file path (OBJ, PLY, STL, OFF, glTF, GLB; :func:`load_mesh`);
* a built-in procedural mesh, optionally with parameters: ``sphere``, ``torus``,
  ``teapot`` (Newell's Bézier patches), ``knot`` — e.g. ``sphere:res=128``,
  ``knot:res=40,p=3,q=5``;
* the name of a mesh of the shared data folder (``venus``, ``stanford-bunny``,
  ``teapot-obj`` for ``teapot.obj``, ...), found as ``<name>.obj`` there;

and any of them may end in ``@TRIANGLES`` to refine to at least that many triangles
by longest-edge bisection (``venus@90000``).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ...base.registry import Registry
from ...errors import SpecError, unknown_choice
from ...testing import shared_root
from ..mesh import Mesh
from .frames import procedural_tangents, uv_tangents, vertex_normals
from .load import load_mesh
from .procedural import knot, sphere, torus
from .subdivide import subdivide
from .teapot import teapot


@dataclass(frozen=True)
class ProceduralMesh:
    """A built-in procedural mesh: ``function(**params) -> Mesh`` with integer ``params``
    (each >= 1, all optional)."""

    name: str
    function: Callable
    params: tuple
    description: str

    def build(self, **params) -> Mesh:
        return self.function(**params)


#: built-in procedural meshes, name -> :class:`ProceduralMesh`
BUILTIN = Registry("procedural mesh", (
    ProceduralMesh("sphere", sphere, ("res",), "UV sphere, 4·res·(res−1) triangles (res=64)"),
    ProceduralMesh("torus", torus, ("res",), "torus, 4·res² triangles (res=64)"),
    ProceduralMesh("teapot", teapot, ("res",),
                   "Newell's 32 Bézier patches, 64·res²−8·res triangles (res=8)"),
    ProceduralMesh("knot", knot, ("res", "p", "q"),
                   "tube around a (p,q) torus knot, 16·res² triangles (res=32)"),
))

__all__ = ["Mesh", "get_mesh", "load_mesh", "sphere", "torus", "teapot", "knot", "subdivide",
           "vertex_normals", "uv_tangents", "procedural_tangents", "BUILTIN", "ProceduralMesh",
           "mesh_names"]


def _shared_meshes() -> dict:
    folder = shared_root() / "meshes"
    if not folder.is_dir():
        return {}
    out = {}
    for p in sorted(folder.glob("*.obj")):
        out[p.stem + "-obj" if p.stem in BUILTIN else p.stem] = p
    return out


def mesh_names() -> list:
    """Built-in names and the meshes of the shared data folder."""
    return list(BUILTIN) + list(_shared_meshes())


def _parse_params(spec: str, text: str, allowed) -> dict:
    params = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        if "=" not in item:
            raise SpecError(f"mesh spec {spec!r}: {item!r} is not param=value")
        k, v = (s.strip() for s in item.split("=", 1))
        if k not in allowed:
            raise unknown_choice(f"parameter of mesh {spec.split(':')[0]!r}", k, allowed)
        try:
            params[k] = int(v)
        except ValueError:
            raise SpecError(f"mesh spec {spec!r}: {k} must be an integer, got {v!r}") from None
        if params[k] < 1:
            raise SpecError(f"mesh spec {spec!r}: {k} must be >= 1")
    return params


def get_mesh(spec, *, normalize: bool = True) -> Mesh:
    """A mesh from a spec (see the module docstring) or a :class:`Mesh` itself.

    Raises
    ------
    SpecError
        Unknown name (the valid names are listed) or bad parameters.
    FileFormatError
        A mesh file that cannot be used.
    """
    if isinstance(spec, Mesh):
        return spec
    text = os.fspath(spec).strip()
    target = None
    if "@" in text and not Path(text).exists():
        text, _, tri = text.rpartition("@")
        try:
            target = int(tri)
        except ValueError:
            raise SpecError(f"mesh spec {spec!r}: {tri!r} after '@' is not a triangle count") from None
    mesh = _resolve(text, normalize)
    if target is not None and mesh.n_triangles < target:
        mesh = subdivide(mesh, target=target)
    return mesh


def _resolve(text: str, normalize: bool) -> Mesh:
    path = Path(text)
    if path.exists() or path.suffix.lower() in (".obj", ".ply", ".stl", ".off", ".glb", ".gltf"):
        return load_mesh(path, normalize=normalize)
    name, _, rest = text.partition(":")
    if name in BUILTIN:
        entry = BUILTIN[name]
        return entry.build(**_parse_params(text, rest, entry.params))
    shared = _shared_meshes()
    if name in shared and not rest:
        return load_mesh(shared[name], normalize=normalize, name=name)
    raise unknown_choice("mesh", text, list(BUILTIN) + list(shared) + ["<path to .obj/.ply/.glb/...>"])
