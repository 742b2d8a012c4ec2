"""``brdfactor export FILE --wgsl DIR`` / ``--glsl DIR``: a drop-in shader for an engine.

Writes a stand-alone shader function ``brdf_factored(l, v) -> vec3`` (α baked in,
texture and sampler bindings declared), the textures — for a log-interpolated fit
(brdfactor's default) ``log8``: 8-bit PNG codes of the log texels, decoded in the
shader; for a linear one 8-bit PNG and float32 .npy of the texels (``--encoding``
overrides) — and a README.md on the bindings, the frame convention and the inputs.
"""
from __future__ import annotations

from ..errors import InputError
from ..factor.model import FactoredBRDF
from ..registry import open_source
from ..render.export import export_wgsl
from ..render.glsl import export_glsl


def register(sub):
    p = sub.add_parser("export", help="export a factor file as a WGSL or GLSL shader with its textures",
                       description=__doc__.split("\n\n", 1)[1])
    p.add_argument("file", metavar="FILE", help="factor file (.bfac), or any spec that opens as a factored BRDF")
    p.add_argument("--wgsl", metavar="DIR", help="write a WebGPU (WGSL) shader and its textures into DIR")
    p.add_argument("--glsl", metavar="DIR", help="write a GLSL 4.50 shader and its textures into DIR")
    p.add_argument("--encoding", choices=["log8", "linear"], default=None,
                   help="texture encoding, checked against the model: log8 (8-bit log codes decoded "
                        "in the shader) for log-interpolated fits, linear (rgba8unorm PNG / "
                        "rgba16float .npy) for linear ones; default: the model's own")
    p.add_argument("--textures", choices=["png", "npy", "both"], default="both",
                   help="linear encoding: texture files to write, 8-bit PNG, float32 .npy, or both (default)")
    p.set_defaults(func=run)


def run(args) -> int:
    if not (args.wgsl or args.glsl):
        raise InputError("nothing to do: give --wgsl DIR and/or --glsl DIR")
    brdf = open_source(args.file)
    if not isinstance(brdf, FactoredBRDF):
        raise InputError(f"{args.file}: is a {type(brdf).__name__} ({brdf.name}), not a factored BRDF; "
                         f"factor it first (brdfactor fit) and export the factor file")
    formats = ("png", "npy") if args.textures == "both" else (args.textures,)
    for flag, fn in (("wgsl", export_wgsl), ("glsl", export_glsl)):
        out = getattr(args, flag)
        if out:
            files = fn(brdf, out, formats=formats, encoding=args.encoding)
            print(f"{out}: {flag.upper()} shader for {brdf.name} (layout {brdf.layout.name}): "
                  f"{', '.join(files)}")
    return 0
