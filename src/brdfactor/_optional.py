"""Lazy imports of optional dependencies, with a clear message when missing."""
from __future__ import annotations

import importlib

from .errors import MissingDependencyError

#: module name -> (pip distribution, brdfactor extra that brings it)
_EXTRAS = {
    "h5py": ("h5py", "hdf5"),
    "matplotlib": ("matplotlib", "plot"),
    "wgpu": ("wgpu", "render"),
    "trimesh": ("trimesh", "render"),
    "rendercanvas": ("rendercanvas", "render"),
    "glfw": ("glfw", "render"),
    "flip_evaluator": ("flip-evaluator", "render"),
    "OpenEXR": ("openexr", "render"),
    "mitsuba": ("mitsuba", "test"),
}


def require(module: str, feature: str = ""):
    """Import *module* or raise :class:`MissingDependencyError` naming the extra.

    Parameters
    ----------
    module : str
        Importable module name, e.g. ``"h5py"``.
    feature : str
        What needs it, for the message ("reading Neural-BRDF .h5 files").
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - depends on the environment
        dist, extra = _EXTRAS.get(module, (module, "all"))
        what = f" for {feature}" if feature else ""
        raise MissingDependencyError(
            f"{module} is needed{what} but is not installed; "
            f"install it with: pip install 'brdfactor[{extra}]' (or pip install {dist})"
        ) from exc
