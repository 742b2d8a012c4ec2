r"""Cook–Torrance microfacet reflection with GGX or Beckmann normals.

R. L. Cook and K. E. Torrance, "A reflectance model for computer graphics",
ACM Trans. Graph. 1(1), 1982; GGX distribution and Smith shadowing after
B. Walter, S. R. Marschner, H. Li, K. E. Torrance, "Microfacet models for refraction
through rough surfaces", EGSR 2007; height-correlated Smith form after E. Heitz,
"Understanding the masking-shadowing function in microfacet-based BRDFs", JCGT 3(2), 2014;
Fresnel after C. Schlick, Computer Graphics Forum 13(3), 1994.

.. math::

    f(\omega_i, \omega_o) = \frac{k_d}{\pi}
        + k_s \frac{F(\omega_i\cdot\mathbf{h})\, D(\mathbf{h})\, G_2(\omega_i, \omega_o)}
                 {4 \cos\theta_i \cos\theta_o}

with the **height-correlated** Smith term
:math:`G_2 = 1 / (1 + \Lambda(\omega_i) + \Lambda(\omega_o))` and

* GGX (anisotropic): :math:`D = 1 / \big(\pi\alpha_x\alpha_y
  (h_x^2/\alpha_x^2 + h_y^2/\alpha_y^2 + h_z^2)^2\big)`,
  :math:`\Lambda = (\sqrt{1 + a^2} - 1)/2`, :math:`a^2 = (\alpha_x^2 w_x^2 + \alpha_y^2 w_y^2)/w_z^2`;
* Beckmann: :math:`D = \exp(-\tan^2\theta_h/\alpha^2) / (\pi\alpha^2\cos^4\theta_h)`,
  :math:`\Lambda = \big(e^{-\mu^2}/(\mu\sqrt\pi) - \operatorname{erfc}\mu\big)/2`,
  :math:`\mu = 1/(\alpha\tan\theta)`.

Both D are normalised over projected area, :math:`\int D(\mathbf h)\cos\theta_h\,d\omega_h = 1`,
and :math:`G_2 \le G_1`, so the specular albedo is at most :math:`k_s\max F \le k_s`;
with :math:`k_d + k_s \le 1` (checked) the directional albedo is at most 1.
"""
from __future__ import annotations

import numpy as np

from ..base.model import AnalyticModel, Param
from ._common import check_sum_le_one, erfc, half_vector, schlick

_F0 = Param("f0", (0.95, 0.64, 0.54), 0.0, 1.0, "Schlick reflectance at normal incidence (copper)")
_KS = Param("ks", (1.0, 1.0, 1.0), 0.0, 1.0, "specular weight (kd+ks <= 1)")
_KD = Param("kd", (0.0, 0.0, 0.0), 0.0, 1.0, "Lambert diffuse albedo (kd+ks <= 1)")


def ggx_d(h: np.ndarray, ax: float, ay: float) -> np.ndarray:
    """Anisotropic GGX distribution D(h) of unit half vectors ``h`` (N, 3)."""
    t = (h[:, 0] / ax) ** 2 + (h[:, 1] / ay) ** 2 + h[:, 2] ** 2
    return 1.0 / (np.pi * ax * ay * t * t)


def ggx_lambda(w: np.ndarray, ax: float, ay: float) -> np.ndarray:
    """Smith Λ of GGX for directions ``w`` (N, 3), z > 0."""
    a2 = ((ax * w[:, 0]) ** 2 + (ay * w[:, 1]) ** 2) / w[:, 2] ** 2
    return 0.5 * (np.sqrt(1.0 + a2) - 1.0)


def beckmann_d(h: np.ndarray, ax: float, ay: float) -> np.ndarray:
    """Anisotropic Beckmann distribution D(h)."""
    z2 = h[:, 2] ** 2
    e = ((h[:, 0] / ax) ** 2 + (h[:, 1] / ay) ** 2) / z2
    return np.exp(-e) / (np.pi * ax * ay * z2 * z2)


def beckmann_lambda(w: np.ndarray, ax: float, ay: float) -> np.ndarray:
    """Smith Λ of Beckmann (exact, with erfc)."""
    s = np.sqrt((ax * w[:, 0]) ** 2 + (ay * w[:, 1]) ** 2)  # alpha * sin(theta)
    mu = w[:, 2] / np.maximum(s, 1e-300)
    with np.errstate(over="ignore", under="ignore"):
        lam = 0.5 * (np.exp(-mu * mu) / (mu * np.sqrt(np.pi)) - erfc(mu))
    return np.where(mu > 30.0, 0.0, np.maximum(lam, 0.0))


class _Microfacet(AnalyticModel):
    _d = staticmethod(ggx_d)
    _lambda = staticmethod(ggx_lambda)
    isotropic = True
    reciprocal = True
    energy_conserving = True

    def _alphas(self):
        return self.alpha, self.alpha

    def _validate(self) -> None:
        check_sum_le_one(self.model_name, "kd", self.kd, "ks", self.ks)

    def distribution(self, h: np.ndarray) -> np.ndarray:
        """D(h) for unit half vectors ``h`` (N, 3)."""
        return self._d(h, *self._alphas())

    def _eval(self, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        ax, ay = self._alphas()
        h = half_vector(wi, wo)
        g2 = 1.0 / (1.0 + self._lambda(wi, ax, ay) + self._lambda(wo, ax, ay))
        spec = self._d(h, ax, ay) * g2 / (4.0 * wi[:, 2] * wo[:, 2])
        fres = schlick(self.f0, np.einsum("ij,ij->i", wi, h))
        return self.kd[None, :] / np.pi + self.ks[None, :] * fres * spec[:, None]


class GGX(_Microfacet):
    """Cook–Torrance with the GGX (Trowbridge–Reitz) distribution, height-correlated Smith G.

    Parameters
    ----------
    alpha : float in [0.001, 1], default 0.3
        GGX roughness (slope scale).
    f0 : RGB in [0, 1], default copper 0.95/0.64/0.54
        Schlick Fresnel reflectance at normal incidence.
    ks : RGB in [0, 1], default 1
        Specular weight.
    kd : RGB in [0, 1], default 0
        Lambert diffuse albedo; ``kd + ks <= 1``.
    """

    model_name = "ggx"
    reference = ("Cook & Torrance, ACM TOG 1982; GGX: Walter, Marschner, Li, Torrance, EGSR 2007; "
                 "height-correlated Smith: Heitz, JCGT 2014; Schlick 1994")
    PARAMS = (Param("alpha", 0.3, 1e-3, 1.0, "GGX roughness"), _F0, _KS, _KD)


class GGXAniso(_Microfacet):
    """Anisotropic GGX Cook–Torrance (roughness alpha_x along the tangent, alpha_y across).

    Parameters
    ----------
    alpha_x, alpha_y : float in [0.001, 1], defaults 0.1 and 0.4
        GGX roughness along x (tangent) and y (bitangent).
    f0, ks, kd :
        As for ``ggx``.
    """

    model_name = "ggx-aniso"
    reference = GGX.reference
    isotropic = False
    PARAMS = (Param("alpha_x", 0.1, 1e-3, 1.0, "GGX roughness along the tangent x"),
              Param("alpha_y", 0.4, 1e-3, 1.0, "GGX roughness along the bitangent y"), _F0, _KS, _KD)

    def _alphas(self):
        return self.alpha_x, self.alpha_y

    def _validate(self) -> None:
        super()._validate()
        self.isotropic = self.alpha_x == self.alpha_y


class Beckmann(_Microfacet):
    """Cook–Torrance with the Beckmann distribution (as in the 1982 paper), height-correlated Smith G.

    Parameters
    ----------
    alpha : float in [0.001, 1], default 0.3
        Beckmann RMS slope m.
    f0, ks, kd :
        As for ``ggx``.
    """

    model_name = "beckmann"
    reference = ("Cook & Torrance, ACM TOG 1982 (Beckmann distribution); Smith G for Beckmann: "
                 "Walter et al. EGSR 2007, height-correlated: Heitz JCGT 2014; Schlick 1994")
    PARAMS = (Param("alpha", 0.3, 1e-3, 1.0, "Beckmann RMS slope"), _F0, _KS, _KD)
    _d = staticmethod(beckmann_d)
    _lambda = staticmethod(beckmann_lambda)


MODELS = [GGX, GGXAniso, Beckmann]
