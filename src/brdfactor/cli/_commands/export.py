"""``brdfactor export``: writing the shaders and textures, each folder whole or not at all
(the arguments: :mod:`brdfactor.cli.export`)."""
from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from pathlib import Path

from ..._io import OutputError
from ...errors import InputError
from ...factor.model import FactoredBRDF
from ...registry import open_source
from ...render.export import export_wgsl
from ...render.glsl import export_glsl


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
