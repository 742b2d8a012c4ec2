r"""A material's reflection lobes under an environment, tabulated over the view direction.

For a view direction :math:`\omega_o` (local frame) the lighting integral weighs the
environment with the lobe :math:`g(\omega_i) = f(\omega_i, \omega_o)\cos\theta_i`. The table
holds, on an ``R x R`` parabolic map of :math:`\omega_o` (texel centres; the outer ring on
the horizon, clamped to :data:`MAX_VIEW_ANGLE`), per colour channel *c*,

.. math:: g_c(\omega_i) \approx a_c\, K_1(n\cdot\omega_i) + s_c\, \frac1T \sum_{k=1}^{T}
          K_{(\ell)}(\mathbf d_k\cdot\omega_i), \qquad a_c + s_c = A_c = \int g_c\, d\omega_i,

with :math:`K_n = \tfrac{n+1}{2\pi}\max(\cos,0)^n` the normalised clamped cosine lobes of
:mod:`.prefilter` (:math:`K_1` about the normal: the diffuse part; :math:`K_{(\ell)}` the
mix of layers :math:`\lfloor\ell\rfloor, \lceil\ell\rceil` the GPU interpolates). Everything
comes from the factored model itself, by quadrature over the hemisphere of :math:`\omega_i`
(:func:`hemisphere_quadrature`, refined about the specular direction so that 0.3° lobes are
resolved: :func:`~.lobefit.view_quadrature`): the directional albedo :math:`A` (RGB), the lobe axis
:math:`\mathbf d` (local, the mean direction of the part above a diffuse floor, per channel
normalised), its principal spreads :math:`\lambda_1 \ge \lambda_2` in the plane normal to
:math:`\mathbf d` with the major axis :math:`\mathbf e_1`, and, by least squares over the
whole sphere (the part of a lobe below the horizon counts as error: it would gather the
ground), the layer :math:`\ell` and the split :math:`s_c` — with :math:`a_c + s_c = A_c`
exactly, so a white environment returns the albedo (the furnace).

**Anisotropy.** The table is a function of the full :math:`\omega_o`, azimuth included, in
the tangent frame, and :math:`\mathbf d` is a local direction: the lobe moves with the
anisotropy. Its *shape* is kept by :math:`T = 4` taps along the major axis,
:math:`\mathbf d_k \propto \mathbf d + u_k\,c\sqrt{\lambda_1 - \lambda_2}\,\mathbf e_1`,
:math:`u_k = (-3, -1, 1, 3)/\sqrt5` (unit variance): with :math:`c = 1` the taps add
:math:`\lambda_1 - \lambda_2` along :math:`\mathbf e_1` to a layer matching :math:`\lambda_2`, so
the sum has both principal spreads; the least squares picks *c* among
:data:`~.lobefit.SPREAD_FACTORS` per view direction, with the layer. The default is one tap
(the measured trade-off: :mod:`.realtime`); ``taps="auto"`` uses four when the lobe seen from
the normal (where an isotropic BRDF's lobe is round) has an eccentricity
:math:`(\lambda_1-\lambda_2)/(\lambda_1+\lambda_2)` above :data:`ANISOTROPY_THRESHOLD`.
A one-tap table whose axes all lie in the plane of incidence (:data:`PLANAR_TOLERANCE`: an
isotropic BRDF's) stores ``d`` as one angle and needs two textures, not three.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...factor.maps import get_map

#: view texels per side of the table, and the ωi quadrature grid per side (concentric)
DEFAULT_RES, DEFAULT_QUADRATURE = 16, 64
#: the view directions of the outer texels are clamped to this polar angle (degrees)
MAX_VIEW_ANGLE = 88.0
#: unit-variance tap offsets along the major axis, per tap count
TAP_OFFSETS = {1: np.zeros(1), 4: np.array([-3.0, -1.0, 1.0, 3.0]) / np.sqrt(5.0)}
#: the fractions between two layers the fit tries
FRACTIONS = (0.0, 0.25, 0.5, 0.75)
#: the quantile of g / (A K_1) taken as a channel's diffuse floor when finding the lobe axis
FLOOR_QUANTILE = 0.3
#: eccentricity of the lobe seen from the normal above which taps="auto" uses 4 taps
ANISOTROPY_THRESHOLD = 0.1
#: a table is *planar* (its lobe axes in the plane of incidence: one angle per texel, two
#: textures) when no axis leaves that plane by more than this (degrees; view angles >= 5°)
PLANAR_TOLERANCE = 2.0
#: view directions fitted at once (bounds the (chunk, layers, taps, N) kernel array)
_CHUNK = 8


@dataclass
class ViewTable:
    """The fitted lobes of one material (module docstring); arrays ``(R, R, ...)`` over the
    view map, row = t, column = s, as textures are read."""

    albedo: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    level: np.ndarray
    direction: np.ndarray
    axis: np.ndarray
    spread: np.ndarray
    taps: int
    shrink: float
    eccentricity: float = 0.0
    planar: bool = False
    tilt: np.ndarray = None
    #: how :mod:`.shading` gathers with this table (:data:`~.tables.METHODS`)
    method = "lobe"

    @property
    def res(self) -> int:
        return self.albedo.shape[0]

    def textures(self) -> list:
        """The RGBA float16 textures the GPU samples (bilinear, clamp to edge): ``(a, ℓ)``,
        ``(s, spread)``, ``(d, 0)`` and, with taps, ``(e1, 0)``; a :attr:`planar` table
        ``(a, ℓ)``, ``(s, sin θ_d)``, θ_d the signed polar angle of ``d`` toward the mirror side."""
        z = np.zeros(self.level.shape + (1,))
        if self.planar:
            return [np.ascontiguousarray(np.concatenate([c, x[..., None]], axis=-1).astype(np.float16))
                    for c, x in ((self.diffuse, self.level), (self.specular, np.sin(self.tilt)))]
        tex = [np.concatenate([self.diffuse, self.level[..., None]], axis=-1),
               np.concatenate([self.specular, self.spread[..., None]], axis=-1),
               np.concatenate([self.direction, z], axis=-1)]
        if self.taps > 1:
            tex.append(np.concatenate([self.axis, z], axis=-1))
        return [np.ascontiguousarray(t.astype(np.float16)) for t in tex]

    @property
    def nbytes(self) -> int:
        """Bytes of :meth:`textures` on the GPU."""
        return sum(t.nbytes for t in self.textures())

    def lookup(self, wo: np.ndarray) -> dict:
        """The CPU twin of the GPU lookup at local view directions ``wo (N, 3)``: bilinear
        between texel centres of the float16 textures, clamped to the edge; ``d``, ``e1`` unit,
        ``e1`` orthogonal to ``d``. Keys ``a``, ``level``, ``s``, ``spread``, ``d``, ``e1``."""
        tex = self.textures()
        st = 0.5 + 0.5 * self.shrink * wo[:, :2] / (1.0 + wo[:, 2:3])
        vals = [_bilinear(t.astype(np.float64), st) for t in tex]
        if self.planar:
            vt = -wo[:, :2] / np.sqrt(np.maximum(np.einsum("ij,ij->i", wo[:, :2], wo[:, :2]), 1e-12))[:, None]
            sin_t = vals[1][:, 3:4]
            d = np.concatenate([vt * sin_t, np.sqrt(np.maximum(1.0 - sin_t * sin_t, 0.0))], axis=1)
            return {"a": vals[0][:, :3], "level": vals[0][:, 3], "s": vals[1][:, :3], "d": d}
        d = _unit(vals[2][:, :3])
        out = {"a": vals[0][:, :3], "level": vals[0][:, 3], "s": vals[1][:, :3], "spread": vals[1][:, 3], "d": d}
        if self.taps > 1:
            e1 = vals[3][:, :3]
            out["e1"] = _unit(e1 - np.einsum("ij,ij->i", e1, d)[:, None] * d)
        return out


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def _bilinear(tex: np.ndarray, st: np.ndarray) -> np.ndarray:
    """GPU bilinear lookup (texel centres, clamp to edge) of ``tex (R, R, C)`` at ``st (N, 2)``."""
    h, w = tex.shape[:2]
    x, y = st[:, 0] * w - 0.5, st[:, 1] * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    tx, ty = (x - x0)[:, None], (y - y0)[:, None]
    i0, i1 = np.clip(x0, 0, w - 1).astype(int), np.clip(x0 + 1, 0, w - 1).astype(int)
    j0, j1 = np.clip(y0, 0, h - 1).astype(int), np.clip(y0 + 1, 0, h - 1).astype(int)
    return (1 - ty) * ((1 - tx) * tex[j0, i0] + tx * tex[j0, i1]) + ty * ((1 - tx) * tex[j1, i0] + tx * tex[j1, i1])


def view_directions(res: int):
    """The texel-centre view directions ``(R*R, 3)`` of the table (row-major over t, s) and
    the map's shrink (``1 - 1/R``: the outer texel centres on the horizon)."""
    shrink = 1.0 - 1.0 / res
    c = (np.arange(res) + 0.5) / res
    s, t = np.meshgrid(c, c)
    ab = (2.0 * np.stack([s.ravel(), t.ravel()], axis=1) - 1.0) / shrink
    r = np.linalg.norm(ab, axis=1, keepdims=True)
    rmax = np.tan(np.radians(MAX_VIEW_ANGLE) / 2)
    ab = np.where(r > rmax, ab / np.maximum(r, 1e-300) * rmax, ab)
    r2 = np.einsum("ij,ij->i", ab, ab)
    return np.stack([2 * ab[:, 0], 2 * ab[:, 1], 1.0 - r2], axis=1) / (1.0 + r2)[:, None], shrink


def plane_of_incidence(direction: np.ndarray, wo: np.ndarray) -> tuple:
    """``(θ_d (M,), out-of-plane angle (M,))`` of lobe axes ``(M, 3)`` seen from ``wo (M, 3)``:
    the signed polar angle toward the mirror side ``-wo_xy``, and the angle out of that plane
    (radians; both 0 where ``wo`` is the normal)."""
    vt = -wo[:, :2] / np.maximum(np.linalg.norm(wo[:, :2], axis=1, keepdims=True), 1e-12)
    along = np.einsum("ij,ij->i", direction[:, :2], vt)
    across = direction[:, 0] * -vt[:, 1] + direction[:, 1] * vt[:, 0]
    return np.arctan2(along, direction[:, 2]), np.arcsin(np.clip(np.abs(across), 0.0, 1.0))


def hemisphere_quadrature(n: int):
    """Midpoint rule on the concentric equal-area map: ``n²`` directions ``(n², 3)`` and
    the solid angle of each (``2π / n²``)."""
    c = (np.arange(n) + 0.5) / n
    s, t = np.meshgrid(c, c)
    w = get_map("concentric:shrink=1").inverse(np.stack([s.ravel(), t.ravel()], axis=1))
    return _unit(w), 2 * np.pi / (n * n)
