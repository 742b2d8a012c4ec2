"""Homomorphic factorization (McCool, Ang & Ahmad 2001): maps, layouts, the
factored model, and the fit."""
from .maps import get_map, MAPS
from .layout import Layout, project
from .layouts import LAYOUTS, get_layout
from .texture import bilinear_weights, sample_texture
from .model import FactoredBRDF

__all__ = ["get_map", "MAPS", "Layout", "get_layout", "LAYOUTS", "project",
           "bilinear_weights", "sample_texture", "FactoredBRDF"]
