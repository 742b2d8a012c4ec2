"""``brdfactor export FILE --wgsl DIR`` / ``--glsl DIR``: a drop-in shader for an engine.

Writes a stand-alone shader function ``brdf_factored(l, v) -> vec3`` (α baked in,
texture and sampler bindings declared), the textures — for a log-interpolated fit
(brdfactor's default) ``log8``: 8-bit PNG codes of the log texels, decoded in the
shader; for a linear one 8-bit PNG and float32 .npy of the texels (``--encoding``
overrides) — and a README.md on the bindings, the frame convention and the inputs.
WGSL and GLSL go to two different folders (each has its own README.md). Each folder is
written whole or not at all: the files are staged in a hidden folder beside it first.
"""
from __future__ import annotations

import argparse

from ._parser import runs

EXAMPLES = """\
examples:
  brdfactor export satin.bfac --wgsl shader/wgsl --glsl shader/glsl
  brdfactor export satin.bfac -o shader/          # same as --wgsl shader/
  brdfactor export ggx.bfac --glsl glsl/ --encoding linear --textures png
"""


def register(sub):
    p = sub.add_parser("export", help="export a factor file as a WGSL or GLSL shader with its textures",
                       description=__doc__.split("\n\n", 1)[1],
                       epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE", help="factor file (.bfac), or any spec that opens as a factored BRDF")
    p.add_argument("--wgsl", "-o", "--out", dest="wgsl", metavar="DIR",
                   help="write a WebGPU (WGSL) shader and its textures into DIR (-o/--out: the same)")
    p.add_argument("--glsl", metavar="DIR", help="write a GLSL 4.50 shader and its textures into DIR")
    p.add_argument("--encoding", choices=["log8", "linear"], default=None,
                   help="texture encoding, checked against the model: log8 (8-bit log codes decoded "
                        "in the shader) for log-interpolated fits, linear (rgba8unorm PNG / "
                        "rgba16float .npy) for linear ones; default: the model's own")
    p.add_argument("--textures", choices=["png", "npy", "both"], default="both",
                   help="linear encoding: texture files to write, 8-bit PNG, float32 .npy, or both (default)")
    p.set_defaults(func=runs("brdfactor.cli._commands.export:run"))
