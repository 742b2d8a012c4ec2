r"""Parameterisations (u, v) of a direction pair for separable BRDF models.

A separable model reads one set of textures at a direction :math:`u(\omega_i, \omega_o)`
and another at :math:`v(\omega_i, \omega_o)`; both are unit vectors of the upper
hemisphere, so each is stored in a hemisphere map. Each parameterisation here has a
forward map (pairs -> (u, v), what a shader computes) and an inverse
((u, v) -> pairs, used to sample the BRDF on a grid of texel centres).

``wiwo``          :math:`u = \omega_i,\ v = \omega_o` (Fournier 1995; Kautz & McCool 1999).
``halfdiff``      :math:`u = h,\ v = d_{GS}` — the *Gram–Schmidt half-angle/difference
                  vector* parameterisation of Kautz & McCool 1999: a frame
                  :math:`(s, b, h)` is built from the half vector h and the surface
                  tangent :math:`x` by Gram–Schmidt,

                  .. math:: s = \frac{x - (x\cdot h)h}{\|x - (x\cdot h)h\|}, \qquad b = h \times s,

                  and :math:`d_{GS} = (\omega_i\cdot s,\ \omega_i\cdot b,\ \omega_i\cdot h)`.
                  (Written from our reading of the paper's description; the paper's
                  text was not available to check the choice of the tangent as the
                  second Gram–Schmidt vector. Near :math:`h \parallel x`, only at the
                  horizon, the bitangent y is used instead.)
``halfdiff-rus``  :math:`u = h,\ v = d` with d the Rusinkiewicz (1998) difference vector
                  (:func:`brdfactor.directions.difference_vector`): the frame is rotated
                  by :math:`(\phi_h, \theta_h)` rather than built by Gram–Schmidt.
``viewhalf``      :math:`u = \omega_o,\ v = h` — the view/half-vector parameterisation of
                  Lawrence, Rusinkiewicz & Ramamoorthi 2004.

For the three reparameterisations not every (u, v) pair comes from two upper-hemisphere
directions; :meth:`Parameterisation.inverse` reports those as invalid (they are never looked up
when rendering, and get weight 0 in a fit).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..base.registry import Registry
from ..directions.rusinkiewicz import difference_vector, from_rusinkiewicz
from ..directions.spherical import half_vector, to_spherical

_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])


def gram_schmidt_frame(h: np.ndarray):
    """Tangent-aligned frame around *h*: ``s, b`` each ``(N, 3)``, with ``(s, b, h)``
    orthonormal and right-handed (s the tangent x made orthogonal to h)."""
    h = np.asarray(h, dtype=np.float64).reshape(-1, 3)
    s = _X[None, :] - h[:, :1] * h
    n = np.linalg.norm(s, axis=1)
    bad = n < 1e-6
    if bad.any():  # h (anti)parallel to the tangent: use the bitangent
        s[bad] = _Y[None, :] - h[bad, 1:2] * h[bad]
        n[bad] = np.linalg.norm(s[bad], axis=1)
    s /= n[:, None]
    return s, np.cross(h, s)


def difference_gs(wi: np.ndarray, h: np.ndarray) -> np.ndarray:
    """:math:`\\omega_i` in the Gram–Schmidt frame of *h*; ``(N, 3)``, z = ωi·h."""
    s, b = gram_schmidt_frame(h)
    return np.stack([np.einsum("ij,ij->i", wi, s), np.einsum("ij,ij->i", wi, b),
                     np.einsum("ij,ij->i", wi, h)], axis=1)


def _reflect(w, h):
    return 2.0 * np.einsum("ij,ij->i", w, h)[:, None] * h - w


# -- forward maps (wi, wo) -> (u, v) --
def _fw_wiwo(wi, wo):
    return wi, wo


def _fw_halfdiff(wi, wo):
    h = half_vector(wi, wo)
    return h, difference_gs(wi, h)


def _fw_halfdiff_rus(wi, wo):
    h = half_vector(wi, wo)
    return h, difference_vector(wi, wo, h)


def _fw_viewhalf(wi, wo):
    return wo, half_vector(wi, wo)


# -- inverse maps (u, v) -> (wi, wo) --
def _inv_wiwo(u, v):
    return u, v


def _inv_halfdiff(h, d):
    s, b = gram_schmidt_frame(h)
    wi = d[:, :1] * s + d[:, 1:2] * b + d[:, 2:3] * h
    return wi, _reflect(wi, h)


def _inv_halfdiff_rus(h, d):
    th, ph = to_spherical(h)
    td, pd = to_spherical(d)
    return from_rusinkiewicz(th, ph, td, pd)


def _inv_viewhalf(wo, h):
    return _reflect(wo, h), wo


@dataclass(frozen=True)
class Parameterisation:
    """A parameterisation: name, description, forward and inverse maps."""

    name: str
    description: str
    forward: Callable  # (wi, wo) -> (u, v)
    _inverse: Callable  # (u, v) -> (wi, wo)
    names: tuple = ("u", "v")

    def inverse(self, u: np.ndarray, v: np.ndarray):
        """``(wi, wo, ok)``: the pair of each (u, v) and whether it is a valid pair
        (both strictly above the horizon and mapping back to the same (u, v))."""
        u = np.asarray(u, dtype=np.float64).reshape(-1, 3)
        v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
        wi, wo = self._inverse(u, v)
        ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
        if ok.any():  # e.g. viewhalf with wo . h < 0: the pair's half vector is not v
            u2, v2 = self.forward(wi[ok], wo[ok])
            back = (np.abs(u2 - u[ok]).max(axis=1) < 1e-8) & (np.abs(v2 - v[ok]).max(axis=1) < 1e-8)
            ok[np.flatnonzero(ok)[~back]] = False
        return wi, wo, ok


#: name -> :class:`Parameterisation`
PARAMS = Registry("parameterisation", (
    Parameterisation("wiwo", "u = wi, v = wo (light and view directions)", _fw_wiwo, _inv_wiwo,
                     ("wi", "wo")),
    Parameterisation("halfdiff", "u = h, v = wi in the Gram-Schmidt frame of h (Kautz & McCool 1999)",
                     _fw_halfdiff, _inv_halfdiff, ("h", "d")),
    Parameterisation("halfdiff-rus", "u = h, v = Rusinkiewicz difference vector d (Rusinkiewicz 1998)",
                     _fw_halfdiff_rus, _inv_halfdiff_rus, ("h", "d")),
    Parameterisation("viewhalf", "u = wo, v = h (Lawrence, Rusinkiewicz & Ramamoorthi 2004)",
                     _fw_viewhalf, _inv_viewhalf, ("wo", "h")),
))


def get_param(spec) -> Parameterisation:
    """A parameterisation by name (see :data:`PARAMS`) or a :class:`Parameterisation` itself."""
    if isinstance(spec, Parameterisation):
        return spec
    return PARAMS[spec]
