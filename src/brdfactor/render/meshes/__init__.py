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

A built-in name without parameters is the same mesh everywhere (``render``, ``view``,
``demo``, ``bench render``, the API): the registry's default parameters
(:attr:`ProceduralMesh.defaults`). Sizes are bounded *before* anything is built: a
procedural mesh, an ``@N`` refinement and a loaded file may have at most
:data:`~.limits.MAX_TRIANGLES` triangles (a :class:`~brdfactor.errors.SpecError`
stating the limit otherwise), so no spec can exhaust the memory or run for minutes.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..._io import path_exists
from ...base.registry import Registry
from ...registry import parse_key_values
from ...errors import SpecError, unknown_choice
from ...testing import shared_root
from ..mesh import Mesh
from .frames import procedural_tangents, uv_tangents, vertex_normals
from .limits import MAX_TRIANGLES, estimated_bytes
from .load import load_mesh
from .procedural import knot, sphere, torus
from .subdivide import subdivide
from .teapot import teapot


@dataclass(frozen=True)
class ProceduralMesh:
    """A built-in procedural mesh: ``function(**params) -> Mesh`` with integer ``params``.

    ``defaults`` are the parameters of the bare name (one mesh per name in every
    command), ``minimum``/``maximum`` each parameter's valid range, and
    ``triangles(**params)`` the exact triangle count (checked against
    :data:`~.limits.MAX_TRIANGLES` before building).
    """

    name: str
    function: Callable
    params: tuple
    description: str
    defaults: dict
    triangles: Callable
    minimum: dict
    maximum: dict

    def resolve(self, **params) -> dict:
        """The defaults updated with *params*, each checked against its range."""
        full = {**self.defaults, **params}
        for k, v in full.items():
            lo, hi = self.minimum.get(k, 1), self.maximum.get(k)
            if v < lo or (hi is not None and v > hi):
                rng = f">= {lo}" if hi is None else f"within {lo}..{hi}"
                raise SpecError(f"mesh {self.name!r}: {k} must be {rng}, got {v}")
        return full

    def count(self, **params) -> int:
        """Triangles of the mesh with *params* (the defaults for the others)."""
        return int(self.triangles(**self.resolve(**params)))

    def build(self, **params) -> Mesh:
        """The mesh; a :class:`SpecError` stating the limit when it would exceed
        :data:`~.limits.MAX_TRIANGLES` (nothing is built then)."""
        full = self.resolve(**params)
        n = int(self.triangles(**full))
        if n > MAX_TRIANGLES:
            given = ",".join(f"{k}={v}" for k, v in full.items())
            raise SpecError(f"mesh '{self.name}:{given}' would have {n:,} triangles (about "
                            f"{_gb(estimated_bytes(n))} to build); the limit is {MAX_TRIANGLES:,} triangles")
        return self.function(**full)


def _gb(nbytes: int) -> str:
    return f"{nbytes / 2 ** 30:.1f} GB" if nbytes >= 2 ** 30 else f"{nbytes / 2 ** 20:.0f} MB"


#: built-in procedural meshes, name -> :class:`ProceduralMesh`
BUILTIN = Registry("procedural mesh", (
    ProceduralMesh("sphere", sphere, ("res",), "UV sphere, 4·res·(res−1) triangles (res=64: 16,128)",
                   {"res": 64}, lambda res: 4 * res * (res - 1), {"res": 2}, {}),
    ProceduralMesh("torus", torus, ("res",), "torus, 4·res² triangles (res=64: 16,384)",
                   {"res": 64}, lambda res: 4 * res * res, {"res": 3}, {}),
    ProceduralMesh("teapot", teapot, ("res",),
                   "Newell's 32 Bézier patches, 64·res²−8·res triangles (res=16: 16,256)",
                   {"res": 16}, lambda res: 64 * res * res - 8 * res, {"res": 2}, {}),
    ProceduralMesh("knot", knot, ("res", "p", "q"),
                   "tube around a (p,q) torus knot, 16·res² triangles (res=32, p=2, q=3: 16,384)",
                   {"res": 32, "p": 2, "q": 3}, lambda res, p, q: 16 * res * res, {"res": 3},
                   {"p": 64, "q": 64}),
))

__all__ = ["Mesh", "get_mesh", "load_mesh", "sphere", "torus", "teapot", "knot", "subdivide",
           "vertex_normals", "uv_tangents", "procedural_tangents", "BUILTIN", "ProceduralMesh",
           "mesh_names", "MAX_TRIANGLES"]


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
    for k, v in parse_key_values(text, "mesh spec", spec, "param=value").items():
        if k not in allowed:
            raise unknown_choice(f"parameter of mesh {spec.split(':')[0]!r}", k, allowed)
        try:
            params[k] = int(v)
        except ValueError:
            raise SpecError(f"mesh spec {spec!r}: {k} must be an integer, got {v!r}") from None
    return params


def _target(spec, tri: str) -> int:
    """The ``N`` of ``SPEC@N``: an integer within 1..MAX_TRIANGLES."""
    try:
        target = int(tri)
    except ValueError:
        raise SpecError(f"mesh spec {spec!r}: {tri!r} after '@' is not a triangle count") from None
    if not 1 <= target <= MAX_TRIANGLES:
        raise SpecError(f"mesh spec {spec!r}: @{target} is out of range; refine to 1..{MAX_TRIANGLES:,} "
                        f"triangles (about {_gb(estimated_bytes(MAX_TRIANGLES))} at the limit)")
    return target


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
    if not text:
        raise SpecError("empty mesh spec; give a mesh file or a name: " + ", ".join(mesh_names()))
    target = None
    if "@" in text and not path_exists(Path(text)):
        text, _, tri = text.rpartition("@")
        target = _target(spec, tri)
    mesh = _resolve(text, normalize)
    if target is not None and mesh.n_triangles < target:
        mesh = subdivide(mesh, target=target)
    return mesh


def _resolve(text: str, normalize: bool) -> Mesh:
    path = Path(text)
    if path_exists(path) or path.suffix.lower() in (".obj", ".ply", ".stl", ".off", ".glb", ".gltf"):
        return load_mesh(path, normalize=normalize)
    name, _, rest = text.partition(":")
    if name in BUILTIN:
        entry = BUILTIN[name]
        return entry.build(**_parse_params(text, rest, entry.params))
    shared = _shared_meshes()
    if name in shared and not rest:
        return load_mesh(shared[name], normalize=normalize, name=name)
    shown = text if len(text) <= 80 else text[:77] + "..."
    raise unknown_choice("mesh", shown, list(BUILTIN) + list(shared) + ["<path to .obj/.ply/.glb/...>"])
