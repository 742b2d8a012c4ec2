"""Bounds on the meshes brdfactor builds or loads, checked before any work.

A mesh costs about 100 bytes per triangle while it is built (float64 positions,
normals, tangents, UVs and the face list, plus the temporaries of the tangent frame
and of longest-edge bisection), and the renderer uploads ~40 bytes per triangle; the
limit keeps a mesh under ~0.5 GB and its construction under ~15 s on a laptop core.
"""
from __future__ import annotations

#: the most triangles of a procedural mesh, of ``@N`` refinement and of a loaded file
MAX_TRIANGLES = 2_000_000
#: the largest mesh file read (bytes): more than MAX_TRIANGLES in any of the formats
MAX_FILE_BYTES = 1 << 30
#: approximate bytes per triangle while a mesh is built (see the module docstring)
BYTES_PER_TRIANGLE = 100


def estimated_bytes(triangles: int) -> int:
    """Approximate peak memory of building a mesh of *triangles* triangles."""
    return int(triangles) * BYTES_PER_TRIANGLE
