r"""Interface of a hemisphere map.

A map sends a unit direction :math:`\omega` (local frame, normally :math:`z \ge 0`) to
texture coordinates :math:`(s, t) \in [0, 1]^2`; :math:`s` runs along texture columns
and :math:`t` along rows, as a GPU samples them. Every map has a forward map, its
inverse, and the Jacobian :math:`|d\omega / (ds\,dt)|` (steradians per unit of
texture area), used for solid-angle weighting and to draw texels on the sphere.

Maps are *shrunk* by a factor ``shrink`` <= 1 around the centre (s, t) = (½, ½):
the hemisphere then fills only the inner part of the square, leaving a margin of
texels that bilinear filtering can blend with near the horizon. The 2001 factor
database uses a parabolic map with ``shrink = 7/8`` (Sh: s = ½ + 7/16 · x/(1+z)).

Shader twins
------------
The GPU reads the same textures, so every map also provides its forward map in each
shader language, as the class attributes ``wgsl`` and ``glsl``: the text of one short
function ``brdf_map_<map_name>(w, shrink)`` returning (s, t) — with the signature of
:data:`SHADER_SIGNATURES` — that computes ``forward`` in float32. The renderer's shader,
the exported WGSL and the exported GLSL take the map functions from there
(:func:`brdfactor.render.shaders.shader_header`), and the render tests check each twin
against :meth:`HemisphereMap.forward` on the GPU. A map without a twin works in Python;
generating a shader for it raises :class:`MissingShaderTwinError`.
"""
from __future__ import annotations

import abc

import numpy as np

from ...errors import BRDFactorError, InputError, unknown_choice

#: the signature of a map's shader twin, per shader language (``{name}``: ``map_name``)
SHADER_SIGNATURES = {
    "wgsl": "fn brdf_map_{name}(w: vec3<f32>, shrink: f32) -> vec2<f32>",
    "glsl": "vec2 brdf_map_{name}(vec3 w, float shrink)",
}


class MissingShaderTwinError(BRDFactorError, NotImplementedError):
    """A hemisphere map has no shader function in the language a shader is generated in."""


class HemisphereMap(abc.ABC):
    """Base class: subclasses implement the unshrunk map on the square [-1, 1]²."""

    map_name: str = ""
    #: texture rows the map spans: 2 (a 2-D map of the hemisphere) or 1 (a polar map of θ
    #: alone, read from a one-row texture: :mod:`.polar`)
    dims: int = 2
    #: default shrink (overridden per map)
    default_shrink: float = 1.0
    #: shader twins of :meth:`forward`: the text of ``brdf_map_<map_name>(w, shrink)`` in
    #: WGSL and in GLSL (signatures: :data:`SHADER_SIGNATURES`); every map must set both
    wgsl: str = ""
    glsl: str = ""

    def __init__(self, shrink: float | None = None):
        self.shrink = float(self.default_shrink if shrink is None else shrink)
        if not (0.0 < self.shrink <= 1.0):
            raise InputError(f"{self.map_name} map: shrink must be in (0, 1], got {self.shrink}")

    # -- the unshrunk map between the hemisphere and the square [-1, 1]² --
    @abc.abstractmethod
    def _to_square(self, w: np.ndarray) -> np.ndarray:
        """(N, 3) unit directions -> (N, 2) points of [-1, 1]²."""

    @abc.abstractmethod
    def _from_square(self, ab: np.ndarray) -> np.ndarray:
        """(N, 2) points of [-1, 1]² -> (N, 3) unit directions."""

    @abc.abstractmethod
    def _square_jacobian(self, ab: np.ndarray) -> np.ndarray:
        """|dω / (da db)| at (N, 2) square points."""

    @classmethod
    def shader_twin(cls, lang: str) -> str:
        """The text of this map's ``brdf_map_<map_name>`` function in *lang* (``"wgsl"``
        or ``"glsl"``); :class:`MissingShaderTwinError` when the class does not define it."""
        if lang not in SHADER_SIGNATURES:
            raise unknown_choice("shader language", lang, SHADER_SIGNATURES)
        text = getattr(cls, lang, "") or ""
        signature = SHADER_SIGNATURES[lang].format(name=cls.map_name)
        where = f"{cls.__module__}.{cls.__qualname__}"
        if not text.strip():
            raise MissingShaderTwinError(
                f"hemisphere map {cls.map_name!r} ({where}) has no {lang.upper()} twin: set its class "
                f"attribute `{lang}` to the text of `{signature} {{ ... }}` (see brdfactor.factor.maps.base)")
        if signature not in text:
            raise MissingShaderTwinError(
                f"the {lang.upper()} twin of hemisphere map {cls.map_name!r} ({where}) does not define "
                f"`{signature}`")
        return text.strip("\n") + "\n"

    # -- public API, in texture coordinates --
    def forward(self, w) -> np.ndarray:
        """Directions ``(N, 3)`` -> texture coordinates ``(N, 2)`` (s, t)."""
        w = np.asarray(w, dtype=np.float64).reshape(-1, 3)
        st = self._to_square(w) * (0.5 * self.shrink)
        st += 0.5
        return st

    def inverse(self, st) -> np.ndarray:
        """Texture coordinates ``(N, 2)`` -> unit directions ``(N, 3)``."""
        st = np.asarray(st, dtype=np.float64).reshape(-1, 2)
        return self._from_square((2.0 * st - 1.0) / self.shrink)

    def jacobian(self, st) -> np.ndarray:
        """Solid angle per unit texture area, |dω/(ds dt)|, at ``(N, 2)`` coordinates."""
        st = np.asarray(st, dtype=np.float64).reshape(-1, 2)
        ab = (2.0 * st - 1.0) / self.shrink
        return self._square_jacobian(ab) * (2.0 / self.shrink) ** 2

    def inside(self, st) -> np.ndarray:
        """True where texture coordinates map to the upper hemisphere."""
        st = np.asarray(st, dtype=np.float64).reshape(-1, 2)
        return self._inside_square((2.0 * st - 1.0) / self.shrink)

    def _inside_square(self, ab: np.ndarray) -> np.ndarray:
        return self._from_square(ab)[:, 2] >= 0.0

    def spec(self) -> str:
        return f"{self.map_name}:shrink={self.shrink:.17g}"

    def __repr__(self) -> str:
        return f"{type(self).__name__}(shrink={self.shrink:g})"

    def __eq__(self, other) -> bool:
        return type(self) is type(other) and self.shrink == other.shrink

    def __hash__(self) -> int:
        return hash((self.map_name, self.shrink))
