r"""Real-time image-based lighting: an environment prepared for the GPU, and its CPU twin.

The radiance of a pixel under an environment (frame and view as
:func:`brdfactor.render.reference.shade_points`) is computed in one pass as

.. math:: L(\omega_o) = \underbrace{\sum_k E_k\, f(l_k, \omega_o)\, (n\cdot l_k)}_{\text{key lights}}
          + a(\omega_o)\, P_1(n) + s(\omega_o)\, \frac1T\sum_k P_{(\ell(\omega_o))}(\mathbf d_k),

the key lights (the environment's compact bright sources, :func:`~.lights.extract_key_lights`)
shaded with the exact BRDF in the point-light loop, and the residual environment
through the per-view lobe table of the material (:mod:`.lobes`: diffuse weight *a*,
specular weight *s*, layer ℓ, axis :math:`\mathbf d`, taps) and the clamped-cosine
prefiltered layers :math:`P_n` of the residual (:mod:`.prefilter`; :math:`P_1 = E/\pi`) —
or, for a lobe that no one prefiltered lobe per view holds (a sharp core with long tails),
by filtered importance sampling with the model's own half-vector densities (:mod:`.fis`):
:mod:`.tables` chooses per material, by a probe.
The GPU evaluates exactly this with the same float16 tables (:mod:`.shading` writes the
WGSL); :func:`shade_environment` is the CPU twin.

The environment's rotation about +y is applied at lookup (the direction is turned by
:math:`-\phi` into the map's frame, the key lights by :math:`+\phi` into the world), so
:meth:`EnvLighting.rotated` is free.

Approaches compared, and the default
------------------------------------
Measured by ``python -m brdfactor.render.ibl.study`` (96² images, the sphere and the Venus,
``sky`` and ``venice_sunset_1k.hdr``; ``pqp`` fits, 32² maps, λ = 0.01) against a Monte Carlo
reference of the *same* factored model at 2 % pixel noise (its own noise allows 49–59 dB),
and by ``brdfactor bench render`` (1280×1024, Venus at 90k triangles, lavapipe on 2 shared
cores, modes interleaved frame by frame; ``sky``'s sun is one key light in every mode):

* **default** (key lights, 1 tap, SH diffuse): 47.4–48.3 dB satin, 50.3–54.1 phenolic
  (Neural-BRDF specular-red-phenolic), 40.0–42.6 aluminium (Neural-BRDF), 36.8–43.4 RGL
  cc_green_malachite; ꟻLIP 0.010–0.10. 0.78–0.85 × ``fps_env_ggx`` over five bench runs
  (e.g. 8.1 against 10.3 fps, ``fps_env_lambert`` 12.5); GPU against its CPU twin 51–111 dB.
* the n = 1 layer (exact irradiance up to its texels) instead of SH for the diffuse part:
  within ±0.6 dB of the default once the sun is a key light, one lookup more.
* 4 taps along the lobe's major axis: +0.1–1.2 dB (satin, aluminium), −2 dB on the RGL fit,
  0.64 × ``fps_env_ggx``.
* no key lights (the plain split sum over the prefiltered layers): unchanged where the map
  has no compact source (venice), 12–16 dB worse under the sun (29.8 dB aluminium: below
  the target); about 10 % faster.
* the environment as 64 / 256 median-cut lights through the exact per-light loop
  (Debevec 2005): 48.7 / 49.3 dB satin, 47.3 / 54.1 phenolic, 25.6 / 34.4 aluminium,
  39.5 / 48.0 malachite on the sphere under ``sky``: the lights show as separate highlights
  on anything glossy, sharp or not (256 lights beat the default on the malachite fit, whose
  lobe shape the clamped-cosine layers match worst); 0.09 × ``fps_env_ggx`` at 64 lights.

* **filtered importance sampling** (:mod:`.fis`, Křivánek & Colbert 2008; 32, 64 or 128 taps
  through the model's own h densities, layers up to n = 2¹⁴): measured in session 10 with
  the Monte Carlo references of the fixed sampler (sphere, 48 px, ``sky`` and the three
  shared maps; ``benchmarks/ibl-study-summary.md``): on the `fit --auto` models the lobe
  table scores 28.4–36.5 dB (aluminium), 30.5–38.1 (malachite), 34.5–45.3 (phenolic);
  FIS 36.6–43.9 / 34.6–40.5 / 29.8–37.6 with 32 taps, 38.0–47.8 / 36.7–42.0 / 34.8–43.3
  with 64, 42.8–46.5 (phenolic) with 128 (each with the BRDF evaluated per tap; the
  tabulated weights cost −0.0 to −1.1 dB). ``env_method="auto"`` (:mod:`.tables`) keeps the
  lobe table within 2 dB of the best FIS on a probe environment, else takes that FIS: in the
  study, 128-point patterns for the three auto models (35.1–48.4 dB, both meshes; merged to 89,
  101 and 125 taps, session 11) and for the pqp32 fits
  of aluminium and malachite, the lobe table for the satin and phenolic's pqp32.

The default, ``env_method="auto"``, is the lobe table wherever the probe finds it within 2 dB
of FIS (0.86–0.87 × ``fps_env_ggx`` for a pqp fit, at the target within this shared machine's
run-to-run noise; 0.60–0.76 for the multi-term `fit --auto` models, whose key light costs
their own point-light lookups where GGX's is arithmetic) and FIS where it is not: the sharp
metals, at 0.04–0.06 × on lavapipe (two lookups a tap; session 11's merged taps 1.3 × faster
than session 10's). ``env_method="lobe"`` keeps the lobe table's speed at its error. Tables on the GPU: prefiltered
layers 15.7 MB (15 × 256 × 512 rgba16float, the default rows since session 13; 3.9 MB at 128 rows; GGX's 8.4 MB,
8 layers, + 8 KB DFG table), lobe
table 4–8 KB per material, SH 144 B, 32 B per key light.

**Factored vs exact** (both Monte Carlo; pqp32 fits, session 7): satin 38.1–41.8 dB under the environments against
39.1–39.9 under the render command's three lights; phenolic 27.1–32.5 against 31.9–33.1;
aluminium 17.4–21.0 against 28.6–29.4; malachite 21.1–25.1 against 21.4. An environment reflected in a glossy surface shows
the specular error of a 32² fit that point lights hide (the exact metal's Monte Carlo is
also at its own noise ceiling, 26–29 dB): that is the fit, not the real-time path.

**Anisotropy** (the satin under ``studio``'s softboxes, where no key light takes over):
turning the tangents by 90° changes the exact image by 21 % (RMS); the real-time image
changes by 67 % of that with 1 tap (correlation 0.94 with the exact change) and 84 % with 4
taps (correlation 0.975), PSNR 40.7 / 43.8 dB (how: :mod:`.lobes`).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ...errors import InputError
from ...factor.model import FactoredBRDF
from ..envmaps import get_envmap, rotation_y
from ..reference import shade_points
from . import sh
from .fis import fis_gather
from .lights import as_lights, extract_key_lights
from .lobes import TAP_OFFSETS
from .montecarlo import shading_points
from .prefilter import DEFAULT_HEIGHT, EXPONENTS, MAX_HEIGHT, lookup, lookup_layers, phong_stack, resample

#: how the diffuse part gathers the environment: the n = 1 layer (exact irradiance up to
#: the texels) or nine SH coefficients (Ramamoorthi & Hanrahan 2001)
DIFFUSE_MODES = ("layer", "sh")


@dataclass
class EnvLighting:
    """An environment prepared for real-time shading (module docstring).

    Attributes
    ----------
    name : str
    rotation : float
        Degrees about +y (applied at lookup).
    stack : (L, H, 2H, 3) float32
        The residual map filtered with the lobes of :data:`~.prefilter.EXPONENTS` (unrotated).
    sh : (9, 3)
        SH coefficients of the residual map (:func:`.sh.project`, unrotated).
    sources : list of (direction, rgb)
        The key lights in the map's frame.
    pixels : (H, 2H, 3) float32
        The residual map itself at the layers' resolution (unrotated).
    """

    name: str
    rotation: float
    stack: np.ndarray
    sh: np.ndarray
    sources: list = field(default_factory=list)
    pixels: np.ndarray = None

    def rotated(self, degrees: float) -> "EnvLighting":
        """The same environment turned by *degrees* more about +y (no recomputation)."""
        return replace(self, rotation=(self.rotation + float(degrees)) % 360.0)

    def lights(self) -> list:
        """The key lights as directional :class:`~brdfactor.render.scene.Light` (world frame)."""
        return as_lights(self.sources, self.rotation)

    def to_map(self, directions: np.ndarray) -> np.ndarray:
        """World directions ``(N, 3)`` in the map's (unrotated) frame: :math:`R_y(-\\phi)\\,\\omega`."""
        return np.asarray(directions, dtype=np.float64) @ rotation_y(-self.rotation).T

    @property
    def nbytes(self) -> dict:
        """Bytes of each GPU table: the prefiltered layers (rgba16float), the SH rows
        (9 vec4 of float32) and the key lights (2 vec4 each)."""
        return {"stack": int(np.prod(self.stack.shape[:3])) * 8, "sh": 9 * 16, "key_lights": 32 * len(self.sources)}


def prepare_environment(env, *, height: int = DEFAULT_HEIGHT, key_lights: bool = True, rotate=None,
                        intensity=None) -> EnvLighting:
    """An :class:`EnvLighting` from an environment spec or :class:`EnvMap` (``rotate`` and
    ``intensity`` as :func:`~brdfactor.render.envmaps.get_envmap` takes them), its layers
    *height* rows (:func:`check_rows`; more than the default: sharper reflections,
    :mod:`.prefilter`)."""
    height = check_rows(height)
    env = get_envmap(env, rotate=rotate, intensity=intensity)
    residual, sources = extract_key_lights(env) if key_lights else (env, [])
    pixels = resample(residual, height)
    stack = phong_stack(pixels)
    coeffs = sh.project(pixels)
    return EnvLighting(name=env.name or "environment", rotation=env.rotation, stack=stack, sh=coeffs,
                       sources=sources, pixels=pixels.astype(np.float32))


def check_rows(height, what: str = "environment rows") -> int:
    """*height* as the rows of a prefiltered stack: a power of two from 16 to
    :data:`~.prefilter.MAX_HEIGHT`, else an :class:`~brdfactor.errors.InputError` naming
    *what* (e.g. the command-line option)."""
    try:
        rows = int(height)
    except (TypeError, ValueError):
        rows = 0
    if rows != height or not 16 <= rows <= MAX_HEIGHT or rows & (rows - 1):
        raise InputError(f"{what} must be a power of two from 16 to {MAX_HEIGHT}, got {height!r}")
    return rows


def gather(lighting: EnvLighting, table, frames, wo: np.ndarray, diffuse: str = "sh") -> np.ndarray:
    """The residual environment's part ``(N, 3)`` of the radiance at points with local
    frames ``(t, b, n)`` and local view directions *wo*, from the lobe *table*."""
    t, b, n = frames
    look = table.lookup(wo)

    def world(v):
        return v[:, :1] * t + v[:, 1:2] * b + v[:, 2:3] * n

    if diffuse == "sh":
        irr = sh.irradiance(lighting.sh, lighting.to_map(n)) / np.pi
    else:
        irr = lookup(lighting.stack[0], lighting.to_map(n))
    d = world(look["d"])
    if table.taps == 1:
        spec = lookup_layers(lighting.stack, lighting.to_map(d), look["level"])
    else:
        e1 = world(look["e1"])
        spec = np.zeros_like(d)
        for u in TAP_OFFSETS[table.taps]:
            dk = d + (u * look["spread"])[:, None] * e1
            dk /= np.linalg.norm(dk, axis=1, keepdims=True)
            spec += lookup_layers(lighting.stack, lighting.to_map(dk), look["level"]) / table.taps
    return look["a"] * irr + look["s"] * spec


def shade_environment(gbuffer, camera, material, lighting: EnvLighting, table, *, lights=(),
                      diffuse: str = "sh", quantize=None) -> np.ndarray:
    """Radiance ``(H, W, 3)`` of a G-buffer under *lighting* (and extra *lights*): the CPU
    twin of the GPU's environment pass, *table* a lobe table (:mod:`.lobes`) or FIS taps
    (:mod:`.fis`). Key and extra lights are shaded with the exact BRDF (``quantize``: the
    texture format, as the GPU reads a factored material)."""
    idx, frames, wo = shading_points(gbuffer, camera)
    mask = np.asarray(gbuffer.mask, dtype=bool)
    out = np.zeros((mask.size, 3))
    if table.method == "fis":
        out[idx] = fis_gather(lighting, table, frames, wo, material)
    else:
        out[idx] = gather(lighting, table, frames, wo, diffuse)
    every = list(lighting.lights()) + list(lights)
    if every and idx.size:
        p = np.asarray(gbuffer.position, dtype=np.float64).reshape(-1, 3)[idx]
        nrm = np.asarray(gbuffer.normal).reshape(-1, 3)[idx]
        tan = np.asarray(gbuffer.tangent).reshape(-1, 3)[idx]
        kw = {"quantize": quantize} if isinstance(material, FactoredBRDF) else {}
        out[idx] += shade_points(p, nrm, tan, camera.eye, every, material, **kw)
    return out.reshape(mask.shape + (3,))


__all__ = ["EnvLighting", "prepare_environment", "check_rows", "shade_environment", "gather", "DIFFUSE_MODES", "EXPONENTS"]
