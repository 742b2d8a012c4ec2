"""Small pieces shared by the analytic models (not a model module: not registered)."""
from __future__ import annotations

import numpy as np

from ..errors import InputError


def schlick(f0: np.ndarray, cos: np.ndarray) -> np.ndarray:
    r"""Schlick's Fresnel approximation :math:`F = F_0 + (1 - F_0)(1 - \cos)^5`.

    Parameters
    ----------
    f0 : (3,) array
        Reflectance at normal incidence, per RGB channel.
    cos : (N,) array
        Cosine of the angle between the direction and the (micro)normal.

    Returns
    -------
    (N, 3) array
    """
    c5 = (1.0 - np.clip(cos, 0.0, 1.0)) ** 5
    return f0[None, :] + (1.0 - f0[None, :]) * c5[:, None]


def check_sum_le_one(model: str, a_name: str, a: np.ndarray, b_name: str, b: np.ndarray) -> None:
    """Raise InputError naming both parameters if ``a + b > 1`` in some channel."""
    s = np.asarray(a) + np.asarray(b)
    if np.any(s > 1.0 + 1e-12):
        k = int(np.argmax(s))
        raise InputError(
            f"{model}: parameters {a_name} + {b_name} must not exceed 1 in any channel "
            f"(energy conservation); channel {'RGB'[k]} has {a_name}+{b_name}={s.flat[k]:g}")


def half_vector(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """Normalised half vector of above-horizon directions, ``(N, 3)``."""
    h = wi + wo
    return h / np.linalg.norm(h, axis=1, keepdims=True)


def rgb_outer(scalar: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """``scalar[:, None] * rgb[None, :]`` -> ``(N, 3)``."""
    return scalar[:, None] * np.asarray(rgb)[None, :]


#: W. J. Cody's rational Chebyshev approximations of erf and erfc ("Rational Chebyshev
#: approximations for the error function", Math. Comp. 23, 1969; his SPECFUN CALERF):
#: erf on |x| <= 0.46875 (A/B), erfc on 0.46875..4 (C/D) and beyond 4 (P/Q)
_ERF_A = (3.16112374387056560e00, 1.13864154151050156e02, 3.77485237685302021e02,
          3.20937758913846947e03, 1.85777706184603153e-1)
_ERF_B = (2.36012909523441209e01, 2.44024637934444173e02, 1.28261652607737228e03, 2.84423683343917062e03)
_ERFC_C = (5.64188496988670089e-1, 8.88314979438837594e00, 6.61191906371416295e01, 2.98635138197400131e02,
           8.81952221241769090e02, 1.71204761263407058e03, 2.05107837782607147e03, 1.23033935479799725e03,
           2.15311535474403846e-8)
_ERFC_D = (1.57449261107098347e01, 1.17693950891312499e02, 5.37181101862009858e02, 1.62138957456669019e03,
           3.29079923573345963e03, 4.36261909014324716e03, 3.43936767414372164e03, 1.23033935480374942e03)
_ERFC_P = (3.05326634961232344e-1, 3.60344899949804439e-1, 1.25781726111229246e-1, 1.60837851487422766e-2,
           6.58749161529837803e-4, 1.63153871373020978e-2)
_ERFC_Q = (2.56852019228982242e00, 1.87295284992346047e00, 5.27905102951428412e-1, 6.05183413124413191e-2,
           2.33520497626869185e-3)


def _cody(t: np.ndarray, num: tuple, den: tuple) -> np.ndarray:
    """Cody's ratio ``(num[-1] t^n + num[0] t^(n-1) + ...) / (t^n + den[0] t^(n-1) + ...)``."""
    xnum, xden = num[-1] * t, t
    for a, b in zip(num[:len(den) - 1], den[:len(den) - 1]):
        xnum, xden = (xnum + a) * t, (xden + b) * t
    return (xnum + num[len(den) - 1]) / (xden + den[-1])


def erfc(x) -> np.ndarray:
    """The complementary error function, elementwise, to double precision (relative error
    below 1e-15, as the C library's; Cody's approximations) in numpy alone: the models
    need not import scipy.special, which takes a third of a second (every command that
    opens a model spec discovers all the model modules)."""
    x = np.asarray(x, dtype=np.float64)
    shape, x = x.shape, x.ravel()
    y = np.abs(x)
    out = np.empty_like(y)
    small = y <= 0.46875
    xs = x[small]
    out[small] = 1.0 - xs * _cody(xs * xs, _ERF_A, _ERF_B)
    rest = ~small  # NaN too
    yr = np.minimum(y[rest], 30.0)  # erfc(y > 27.3) underflows to 0
    mid = yr <= 4.0
    r = np.empty_like(yr)
    r[mid] = _cody(yr[mid], _ERFC_C, _ERFC_D)
    with np.errstate(over="ignore", under="ignore"):
        z = 1.0 / np.square(yr[~mid])
        r[~mid] = (0.5641895835477562869 - z * _cody(z, _ERFC_P, _ERFC_Q)) * np.sqrt(z)
        ysq = np.trunc(yr * 16.0) / 16.0  # exp(-y^2) = exp(-ysq^2) exp(-del): no rounding loss
        r *= np.exp(-ysq * ysq) * np.exp(-(yr - ysq) * (yr + ysq))
    out[rest] = r
    neg = x < -0.46875
    out[neg] = 2.0 - out[neg]
    return out.reshape(shape)
