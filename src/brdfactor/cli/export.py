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
import contextlib
import os
import shutil
import stat
import tempfile
from pathlib import Path

from .._io import OutputError
from ..errors import InputError
from ..factor.model import FactoredBRDF
from ..registry import open_source
from ..render.export import export_wgsl
from ..render.glsl import export_glsl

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
    p.set_defaults(func=run)


def check_out_dir(text: str, flag: str) -> Path:
    """*text* as an output folder: refused if it exists and is not a folder, or if a
    parent of it is a file."""
    path = Path(text)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return path
    except ValueError:
        raise OutputError(text, f"{flag}: not a valid path (it contains a NUL byte)") from None
    except OSError as exc:
        raise OutputError(text, f"{flag}: cannot use as a folder ({exc.strerror})") from None
    if not stat.S_ISDIR(st.st_mode):
        raise OutputError(text, f"{flag}: exists and is not a folder; give a folder (new or existing)")
    return path


def _same_folder(a: Path, b: Path) -> bool:
    return os.path.abspath(os.path.realpath(a)) == os.path.abspath(os.path.realpath(b))


@contextlib.contextmanager
def staged_dir(out: Path):
    """Yield a hidden staging folder beside *out*; on success its files move into *out*
    (created if needed). On failure nothing is left: neither the staging folder nor
    any file in *out*."""
    parent = out.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name[:40] or 'export'}.", dir=parent))
    except OSError as exc:
        raise OutputError(out, f"cannot create the folder ({exc.strerror})") from None
    try:
        yield stage
        try:
            out.mkdir(exist_ok=True)
            for f in sorted(stage.iterdir()):
                os.replace(f, out / f.name)
        except OSError as exc:
            raise OutputError(out, f"cannot write ({exc.strerror})") from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def run(args) -> int:
    if not (args.wgsl or args.glsl):
        raise InputError("nothing to do: give --wgsl DIR and/or --glsl DIR")
    outs = {flag: check_out_dir(getattr(args, flag), f"--{flag}")
            for flag in ("wgsl", "glsl") if getattr(args, flag)}
    if len(outs) == 2 and _same_folder(outs["wgsl"], outs["glsl"]):
        raise InputError(f"--wgsl and --glsl name the same folder {args.wgsl!r}: each writes its own "
                         f"README.md and textures; give two folders, e.g. --wgsl {args.wgsl.rstrip('/')}/wgsl "
                         f"--glsl {args.glsl.rstrip('/')}/glsl")
    brdf = open_source(args.file)
    if not isinstance(brdf, FactoredBRDF):
        raise InputError(f"{args.file}: is a {type(brdf).__name__} ({brdf.name}), not a factored BRDF; "
                         f"factor it first (brdfactor fit) and export the factor file")
    formats = ("png", "npy") if args.textures == "both" else (args.textures,)
    written = []
    with contextlib.ExitStack() as stack:   # both folders staged before either is filled
        for flag, fn in (("wgsl", export_wgsl), ("glsl", export_glsl)):
            if flag in outs:
                stage = stack.enter_context(staged_dir(outs[flag]))
                written.append((flag, fn(brdf, stage, formats=formats, encoding=args.encoding)))
    for flag, files in written:
        print(f"{getattr(args, flag)}: {flag.upper()} shader for {brdf.name} (layout {brdf.layout.name}): "
              f"{', '.join(files)}")
    return 0
