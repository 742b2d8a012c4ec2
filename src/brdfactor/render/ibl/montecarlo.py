r"""A CPU Monte Carlo reference of image-based lighting on a G-buffer.

For every covered pixel (frame and view direction exactly as
:func:`brdfactor.render.reference.shade_points` builds them) the radiance

.. math:: L(x, \omega_o) = \int_\Omega f(\omega_i, \omega_o)\, L_{env}(\omega_i)\,
          \max(n\cdot\omega_i, 0)\, d\omega_i

is the mean of ``spp`` independent estimates (:mod:`.estimators`), with the standard
error :math:`\sigma/\sqrt{n}` from their sample variance. Pixels seen from behind their
shading normal (:math:`n\cdot v \le 0`) and the background are 0, as in the point-light
reference. Samplers (``sampler=``):

``"mis"``          one BRDF and one environment sample per spp, power heuristic (Veach 1997)
``"mis-balance"``  the same with the balance heuristic
``"brdf"``         BRDF sampling only (:func:`~.mis.brdf_sampler`: factored, Lawrence et al. 2004, or cosine)
``"cosine"``       cosine-weighted hemisphere sampling only
``"env"``          environment sampling only (Pharr et al., piecewise-constant 2-D)

Randomness comes from ``numpy.random.default_rng([seed, pass, chunk, batch])``: a result
is a function of its arguments alone. Work proceeds in batches of at most ``chunk``
pixel-samples (bounded memory).
"""
from __future__ import annotations

import time

import numpy as np

from ..._progress import progress_bar
from ...errors import InputError, unknown_choice
from ..envmaps import get_envmap
from ..reference import local_frame
from .estimators import Techniques, estimate, to_local
from .mis import brdf_sampler as _brdf_sampler
from .result import IBLResult, Sums, noise_levels
from .sampling import CosineHemisphere, EnvironmentSampler

#: pixel-samples per batch (bounds the temporaries of one BRDF evaluation)
CHUNK = 1 << 16
#: sampler name -> (BRDF technique, environment technique, MIS heuristic)
SAMPLERS = {"mis": ("brdf", True, "power"), "mis-balance": ("brdf", True, "balance"),
            "brdf": ("brdf", False, None), "cosine": ("cosine", False, None), "env": (None, True, None)}


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def _seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    return int(seed)


def techniques(sampler: str, envmap, source, brdf_sampler=None) -> Techniques:
    """The :class:`~.estimators.Techniques` of a sampler name (:data:`SAMPLERS`);
    *brdf_sampler* replaces the automatic BRDF technique (a local sampler)."""
    if sampler not in SAMPLERS:
        raise unknown_choice("IBL sampler", sampler, SAMPLERS)
    local, world, heuristic = SAMPLERS[sampler]
    if local == "brdf":
        local = brdf_sampler if brdf_sampler is not None else _brdf_sampler(source)
    elif local == "cosine":
        local = CosineHemisphere()
    env = get_envmap(envmap)
    return Techniques(source=source, envmap=env, local=local,
                      world=EnvironmentSampler(env) if world else None, heuristic=heuristic)


def shading_points(gbuffer, camera):
    """The covered, front-facing pixels: ``(flat index (M,), (t, b, n) frames, wo (M, 3))``,
    ``wo`` the local view direction (as :func:`brdfactor.render.reference.shade_points`)."""
    mask = np.asarray(gbuffer.mask, dtype=bool).ravel()
    idx = np.flatnonzero(mask)
    p = np.asarray(gbuffer.position, dtype=np.float64).reshape(-1, 3)[idx]
    t, b, n = local_frame(np.asarray(gbuffer.normal).reshape(-1, 3)[idx],
                          np.asarray(gbuffer.tangent).reshape(-1, 3)[idx])
    v = _unit(np.asarray(camera.eye, dtype=np.float64)[None, :] - p)
    wo = _unit(to_local(v, t, b, n))
    front = wo[:, 2] > 0
    return idx[front], (t[front], b[front], n[front]), wo[front]


def accumulate(tech: Techniques, points, sums: Sums, spp: int, key: tuple, bar=None,
               chunk: int = CHUNK) -> None:
    """Add *spp* estimates per point to *sums* (in place), deterministic in *key*
    (``(seed, pass)``); *points* from :func:`shading_points`; *bar* a progress bar."""
    idx, (t, b, n), wo = points
    m = idx.size
    per = max(1, min(m, int(chunk)))
    k = max(1, int(chunk) // per)
    ncols = 2 * tech.evaluations
    for c, s in enumerate(range(0, m, per)):
        sl = slice(s, min(s + per, m))
        rows = np.arange(sl.start, sl.stop)
        for j in range(0, spp, k):
            kk = min(k, spp - j)
            rng = np.random.default_rng([*key, c, j])
            rep = np.repeat(rows, kk)
            y = estimate(tech, rng.random((rep.size, ncols)), wo[rep], (t[rep], b[rep], n[rep]))
            sums.add(rows, y.reshape(rows.size, kk, 3))
            if bar is not None:
                bar.update(rep.size)


def integrate_gbuffer(gbuffer, camera, envmap, source, *, spp: int = 64, seed: int = 0,
                      sampler: str = "mis", brdf_sampler=None, chunk: int = CHUNK,
                      progress: bool = False) -> IBLResult:
    """Monte Carlo image-based lighting of a G-buffer (module docstring).

    Parameters
    ----------
    gbuffer : GBuffer
        ``(H, W, 3)`` position, normal, tangent and ``(H, W)`` mask.
    camera : Camera
        Its ``eye`` is the viewpoint.
    envmap : EnvMap or str
        The environment (a spec for :func:`~brdfactor.render.envmaps.get_envmap`).
    source : BRDFSource
        Any BRDF: analytic, measured or factored.
    spp : int
        Estimates per pixel (with MIS each uses one sample of each technique).
    seed : int
        The result is a deterministic function of the seed.
    sampler : str
        A key of :data:`SAMPLERS`.
    brdf_sampler : local sampler, optional
        Replaces the automatic BRDF technique (:func:`~.mis.brdf_sampler`).
    chunk : int
        Pixel-samples per batch.
    progress : bool
        Show a progress bar.

    Returns
    -------
    IBLResult
        Radiance and standard error ``(H, W, 3)``, spp, time and noise levels.
    """
    spp = int(spp)
    if spp < 2:
        raise InputError(f"spp must be >= 2 (a standard error needs two estimates), got {spp}")
    t0, seed = time.perf_counter(), _seed(seed)
    tech = techniques(sampler, envmap, source, brdf_sampler)
    points = shading_points(gbuffer, camera)
    sums = Sums(points[0].size)
    with progress_bar(progress, total=points[0].size * spp, desc=f"IBL ({sampler})", unit="sample") as bar:
        accumulate(tech, points, sums, spp, (int(seed), 0), bar, chunk)
    return IBLResult.from_sums(sums, points[0], np.asarray(gbuffer.mask).shape, spp=spp,
                               sampler=sampler, seed=int(seed), evaluations=tech.evaluations * spp,
                               time_s=time.perf_counter() - t0)


#: noise-level name -> its index in :func:`~.result.noise_levels`
METRICS = {"noise": 0, "mean": 1}
#: the options :func:`integrate_until` passes on (as :func:`integrate_gbuffer` takes them)
_OPTIONS = {"seed": 0, "sampler": "mis", "brdf_sampler": None, "chunk": CHUNK, "progress": False}


def integrate_until(gbuffer, camera, envmap, source, *, target: float = 0.01, metric: str = "noise",
                    start_spp: int = 32, max_spp: int = 1 << 16, **options) -> IBLResult:
    r"""Integrate in passes until the noise level is at most *target* (or *max_spp* is spent).

    The standard error falls as :math:`1/\sqrt n`, so after a pass at level :math:`\epsilon`
    with :math:`n` spp the total needed is about :math:`n(\epsilon/\epsilon_*)^2`; the next pass
    adds that (10 % over), at least *start_spp* and at most :math:`3n`. Passes are
    independent (``key = (seed, pass)``), so the result is deterministic too.

    Parameters
    ----------
    gbuffer, camera, envmap, source
        As for :func:`integrate_gbuffer`.
    target : float
        The noise level to reach, relative (0.01: 1 %).
    metric : {"noise", "mean"}
        ``"noise"``: relative RMS pixel noise; ``"mean"``: relative standard error of
        the mean image (:mod:`.result`).
    start_spp, max_spp : int
        The first pass's spp and the most spp spent.
    **options
        ``seed``, ``sampler``, ``brdf_sampler``, ``chunk``, ``progress`` of
        :func:`integrate_gbuffer`.

    Returns
    -------
    IBLResult
        With the total ``spp``; compare its ``noise`` (or ``mean_rel_stderr``) with *target*.
    """
    unknown = sorted(set(options) - set(_OPTIONS))
    if unknown:
        raise InputError(f"integrate_until: unknown options {unknown} (valid: {sorted(_OPTIONS)})")
    if metric not in METRICS:
        raise unknown_choice("noise metric", metric, METRICS)
    if not target > 0 or int(start_spp) < 2 or int(max_spp) < int(start_spp):
        raise InputError(f"need target > 0 and 2 <= start_spp <= max_spp, got {target}, {start_spp}, {max_spp}")
    opt = {**_OPTIONS, **options}
    t0, opt["seed"] = time.perf_counter(), _seed(opt["seed"])
    tech = techniques(opt["sampler"], envmap, source, opt["brdf_sampler"])
    points = shading_points(gbuffer, camera)
    sums = Sums(points[0].size)
    n, step, passes = 0, int(start_spp), 0
    with progress_bar(opt["progress"], desc=f"IBL to {target:g} ({opt['sampler']})", unit="sample") as bar:
        while True:
            accumulate(tech, points, sums, step, (int(opt["seed"]), passes), bar, opt["chunk"])
            n, passes = n + step, passes + 1
            level = noise_levels(*sums.mean_and_stderr())[METRICS[metric]]
            bar.set_postfix_str(f"spp {n}, {metric} {level:.3g}")
            if level <= target or n >= max_spp:
                break
            need = n * (level / target) ** 2 * 1.1
            step = int(min(max(need - n, start_spp), 3 * n, max_spp - n))
    return IBLResult.from_sums(sums, points[0], np.asarray(gbuffer.mask).shape, spp=n,
                               sampler=opt["sampler"], seed=int(opt["seed"]),
                               evaluations=tech.evaluations * n, time_s=time.perf_counter() - t0)
