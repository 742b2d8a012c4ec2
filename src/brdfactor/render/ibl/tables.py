r"""The real-time table of a factored material under an environment: a lobe table or FIS taps.

:data:`METHODS`:

``"lobe"``
    the per-view lobe table of :mod:`.lobes` (diffuse and specular weights, one prefiltered
    lobe about one axis; 2–4 textures, one layer lookup a pixel);
``"fis"``
    filtered importance sampling with the model's own half-vector densities (:mod:`.fis`;
    one small texture, :data:`~.fis.FIS_TAPS` BRDF evaluations and layer lookups a pixel);
``"auto"`` (the default)
    whichever of the two errs less on a *probe*: :data:`PROBE_CONFIGS` view directions and
    random shading frames under :func:`probe_environment`, against the exact lighting
    integral of the model there (:func:`probe_error`). FIS must beat the lobe table by
    :data:`FIS_MARGIN` (it costs a pixel 32 BRDF evaluations); a model without an h factor
    has no FIS. Measured against Monte Carlo of the same models (sphere, 4 environments):
    FIS gains 6–8 dB on the `fit --auto` model of Neural-BRDF aluminium (0.3° core, tails to
    30°; probe error 0.12 against 0.44) and 1–5 dB on that of RGL malachite under three of the
    four maps (−1 dB under the fourth; probe 0.20 against 0.30), and loses 3–11 dB on the
    phenolic's (three products with broad, coloured lobes that 32 fixed taps sample coarsely;
    probe 0.32 against 0.12) and up to 13 dB on the 2-D pqp fits, which all keep the lobe table.

The probe is a map of random discs, 1°–25° in radius and of equal power (a power spectrum
falling like natural scenes': every scale counts), on a dim sky; it has no key lights, which
both methods shade alike. The exact integral is the lobe's quadrature
(:func:`~.lobefit.view_quadrature`, refined about the specular direction) of the probe itself.
"""
from __future__ import annotations

import numpy as np

from ...errors import unknown_choice
from ..envmaps import EnvMap
from .fis import FIS_TAPS, fis_gather, fit_fis_table
from .halfvector import half_vector_densities
from .lobefit import fit_view_table, lobe_samples, view_quadrature
from .lobes import view_directions
from .prefilter import lookup
from .realtime import gather, prepare_environment

METHODS = ("auto", "lobe", "fis")
#: ``"auto"`` takes FIS when its probe error is below this fraction of the lobe table's (the
#: 2-D pqp fit of malachite, FIS and lobe table within ±0.6 dB against Monte Carlo, is at 0.80)
FIS_MARGIN = 0.75
#: view directions of the probe (the texel centres of an 8 x 8 view map), each in a random frame
PROBE_CONFIGS = 64
#: discs of the probe environment, their radii (degrees), its rows, and the seed
PROBE_DISCS, PROBE_RADII, PROBE_HEIGHT, PROBE_SEED = 48, (1.0, 25.0), 128, 7


def probe_environment(seed: int = PROBE_SEED) -> EnvMap:
    """The probe map (module docstring): ``PROBE_HEIGHT x 2 PROBE_HEIGHT`` texels."""
    rng = np.random.default_rng(seed)
    dirs = EnvMap(np.zeros((PROBE_HEIGHT, 2 * PROBE_HEIGHT, 3), np.float32)).directions()
    pix = (0.05 + 0.1 * np.maximum(dirs[..., 1:2], 0.0)) * np.ones(3)
    c = rng.normal(size=(PROBE_DISCS, 3))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    r = np.radians(np.exp(rng.uniform(*np.log(PROBE_RADII), size=PROBE_DISCS)))
    colour = rng.uniform(0.3, 1.0, size=(PROBE_DISCS, 3))
    for ck, rk, col in zip(c, r, colour):
        inside = dirs @ ck > np.cos(rk)
        pix[inside] += col * 0.02 / (1.0 - np.cos(rk))      # equal power per disc
    return EnvMap(pix.astype(np.float32), name="probe")


def _frames(n: int, rng) -> tuple:
    """*n* random right-handed orthonormal frames ``(t, b, n)``, each ``(n, 3)``."""
    q, _ = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    t, nrm = q[:, :, 0], q[:, :, 2]
    return t, np.cross(nrm, t), nrm


def probe_error(material, tables: dict, lighting=None, *, quantize=None) -> dict:
    """Relative RMS error of each table of *tables* (name -> table) against the exact
    integral of *material* on the probe (module docstring); *lighting* the prepared probe."""
    lighting = lighting or prepare_environment(probe_environment(), key_lights=False)
    wo = view_directions(int(np.sqrt(PROBE_CONFIGS)))[0]
    frames = _frames(wo.shape[0], np.random.default_rng(PROBE_SEED))
    wi, w = view_quadrature(wo, 64)
    g = lobe_samples(material, wo, wi) * w[..., None]
    t, b, n = frames
    world = wi[..., :1] * t[:, None] + wi[..., 1:2] * b[:, None] + wi[..., 2:3] * n[:, None]
    env = lookup(lighting.pixels, lighting.to_map(world.reshape(-1, 3))).reshape(world.shape)
    ref = np.einsum("mnc,mnc->mc", g, env)
    out = {}
    for name, table in tables.items():
        if table.method == "fis":
            est = fis_gather(lighting, table, frames, wo, material, quantize=quantize)
        else:
            est = gather(lighting, table, frames, wo, "sh")
        out[name] = float(np.sqrt(np.mean((est - ref) ** 2) / np.mean(ref ** 2)))
    return out


def fit_env_table(material, *, taps=1, method: str = "auto", fis_taps: int = FIS_TAPS, quantize=None):
    """The table of *material* for real-time environment lighting by *method*
    (:data:`METHODS`): a :class:`~.lobes.ViewTable` (``taps``: 1, 4 or ``"auto"``) or a
    :class:`~.fis.FISTable` of ``fis_taps`` taps; ``"auto"`` records the probe errors of
    both in the returned table's ``probe`` attribute."""
    if method not in METHODS:
        raise unknown_choice("environment lighting method", method, METHODS)
    if method == "fis":
        return fit_fis_table(material, fis_taps)
    table = fit_view_table(material, taps=taps)
    if method == "lobe" or not half_vector_densities(material):
        return table
    fis = fit_fis_table(material, fis_taps)
    errors = probe_error(material, {"lobe": table, "fis": fis}, quantize=quantize)
    best = fis if errors["fis"] < FIS_MARGIN * errors["lobe"] else table
    best.probe = errors
    return best
