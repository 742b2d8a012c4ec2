r"""The real-time table of a factored material under an environment: a lobe table or FIS taps.

:data:`METHODS`:

``"lobe"``
    the per-view lobe table of :mod:`.lobes` (diffuse and specular weights, one prefiltered
    lobe about one axis; 2–4 textures, one layer lookup a pixel);
``"fis"``
    filtered importance sampling with the model's own half-vector densities (:mod:`.fis`;
    two small textures (the taps and their weights tabulated over the view), 2N lookups a
    pixel and no BRDF evaluation; N the most of :data:`FIS_TAP_CHOICES`, 128, before merging);
``"auto"`` (the default)
    the lobe table when its score on a *probe* is within :data:`PROBE_TOLERANCE_DB` of the best
    of FIS with 32, 64 or 128 taps, else FIS with the most taps (:func:`probe_scores`): the PSNR,
    tone-mapped, of the real-time estimate against the exact lighting integral at
    :data:`PROBE_CONFIGS` view directions in random shading frames under
    :func:`probe_environment`. A model without an h factor has no FIS.

Why the most taps and not the probe's best count: FIS is consistent (more taps never err more
in expectation), and the probe's own reference cannot rank close counts. Its FIS scores are
20–27 dB where the same tables score 32–45 dB against Monte Carlo, and it ranked 64 taps over
128 for six of seven RGL `fit --auto` models, by 0.0–1.3 dB. Against Monte Carlo (sphere, the
four maps) RGL chm_orange's auto model scored 31.6–34.2 dB with the 64 taps the probe chose,
32.9–36.8 with 128 (34.1–36.9 with 256 rows), and chm_mint's 32.5 against 34.9 dB under
royal_esplanade.

FIS with N taps is a consistent estimator of the lighting integral: it converges to the Monte
Carlo answer as N grows, at 2N lookups a pixel; the lobe table costs one layer lookup
but holds one lobe per view. Measured against Monte Carlo of the same models (sphere, 48 px,
sky and three shared maps; ``benchmarks/ibl-study-summary.md``): the lobe table scores
28.4–36.5 dB on the `fit --auto` model of Neural-BRDF aluminium (a 0.3° core with tails to
30°), FIS 36.6–43.9 with 32 taps, 38.0–47.8 with 64; on the RGL malachite's 30.5–38.1
against 34.6–40.5 and 36.7–42.0; on the phenolic's (three products with broad, coloured
lobes) 34.5–45.3 against 29.8–37.6, 34.8–43.3 and, with 128 taps, 42.8–46.5. The 2-D pqp
fits and the satin score best, or within 2 dB of best, with the lobe table.

The probe is a map of random discs, 1°–25° in radius and of equal power (a power spectrum
falling like natural scenes': every scale counts), on a dim sky; it has no key lights, which
both methods shade alike. The exact integral is the lobe's quadrature
(:func:`~.lobefit.view_quadrature`, refined about the specular direction) of the probe itself.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from ...errors import InputError, unknown_choice
from ..envmaps import EnvMap
from .fis import fis_gather, fit_fis_table
from .lobefit import fit_view_table, lobe_samples, view_quadrature
from .lobes import view_directions
from .prefilter import DEFAULT_HEIGHT, lookup
from .realtime import gather, prepare_environment

METHODS = ("auto", "lobe", "fis")
#: the tap counts FIS is tried with, cheapest first
FIS_TAP_CHOICES = (32, 64, 128)
#: ``"auto"`` keeps the lobe table within this of the best probe score (dB); beyond it, FIS
#: with the best score (with tabulated weights a tap costs two lookups: quality first)
PROBE_TOLERANCE_DB = 2.0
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


@lru_cache(maxsize=1)
def _probe_lighting():
    """The probe prepared for real-time shading (its layers take a second: once a process)."""
    return prepare_environment(probe_environment(), height=PROBE_HEIGHT)


def _frames(n: int, rng) -> tuple:
    """*n* random right-handed orthonormal frames ``(t, b, n)``, each ``(n, 3)``."""
    q, _ = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    t, nrm = q[:, :, 0], q[:, :, 2]
    return t, np.cross(nrm, t), nrm


def probe_scores(material, tables: dict, lighting=None) -> dict:
    """The probe score (dB) of each table of *tables* (name -> table): the PSNR of the
    residual environment's part, Reinhard tone-mapped at the exposure 1 / mean of the exact
    integral (module docstring); *lighting*: the prepared probe (its key lights removed,
    which both methods shade alike)."""
    lighting = lighting or _probe_lighting()
    wo = view_directions(int(np.sqrt(PROBE_CONFIGS)))[0]
    frames = _frames(wo.shape[0], np.random.default_rng(PROBE_SEED))
    wi, w = view_quadrature(wo, 64)
    g = lobe_samples(material, wo, wi) * w[..., None]
    t, b, n = frames
    world = wi[..., :1] * t[:, None] + wi[..., 1:2] * b[:, None] + wi[..., 2:3] * n[:, None]
    env = lookup(lighting.pixels, lighting.to_map(world.reshape(-1, 3))).reshape(world.shape)
    ref = np.einsum("mnc,mnc->mc", g, env)
    k = 1.0 / max(float(ref.mean()), 1e-300)
    out = {}
    for name, table in tables.items():
        if table.method == "fis":
            est = fis_gather(lighting, table, frames, wo, material)
        else:
            est = gather(lighting, table, frames, wo, "sh")
        mse = np.mean((k * est / (1 + k * est) - k * ref / (1 + k * ref)) ** 2)
        out[name] = float(-10.0 * np.log10(max(mse, 1e-30)))
    return out


def fit_env_table(material, *, taps=1, method: str = "auto", fis_taps: int | None = None,
                  rows: int = DEFAULT_HEIGHT):
    """The table of *material* for real-time environment lighting by *method*
    (:data:`METHODS`): a :class:`~.lobes.ViewTable` (``taps``: 1, 4 or ``"auto"``) or a
    :class:`~.fis.FISTable` (``fis_taps`` taps; default: the most of :data:`FIS_TAP_CHOICES`).
    The returned table's ``probe`` attribute holds the scores of the candidates, when a probe
    chose. *rows*: of the stack the FIS taps will read (their merging, :func:`~.fis.merge_groups`)."""
    if method not in METHODS:
        raise unknown_choice("environment lighting method", method, METHODS)
    if method == "fis":
        return fit_fis_table(material, fis_taps or max(FIS_TAP_CHOICES), rows=rows)
    candidates = {}
    if method in ("auto", "lobe"):
        candidates["lobe"] = fit_view_table(material, taps=taps)
    if method == "lobe":
        return candidates["lobe"]
    taps_tried = (fis_taps,) if fis_taps is not None else FIS_TAP_CHOICES
    try:
        candidates.update({f"fis{n}": fit_fis_table(material, n, rows=rows) for n in taps_tried})
    except InputError:   # no h factor, or an h density of zeros: no FIS for this model
        return candidates["lobe"]
    scores = probe_scores(material, candidates)
    if scores["lobe"] >= max(scores.values()) - PROBE_TOLERANCE_DB:
        name = "lobe"   # the cheapest, and close enough
    else:                # FIS is consistent: the most taps (module docstring)
        name = max((k for k in candidates if k != "lobe"), key=lambda k: candidates[k].pattern)
    chosen = candidates[name]
    chosen.probe = scores
    return chosen
