"""Registries of file formats and analytic models, and :func:`open_source`.

Formats and models are discovered from the modules of :mod:`brdfactor.formats`
and :mod:`brdfactor.models` (each a :class:`~brdfactor.base.registry.Registry`): a format
module defines ``FORMATS = [Format(...)]``, a model module ``MODELS = [cls, ...]`` and
optionally ``PRESETS = {name: (model, params, description)}``. Adding a module is all it
takes to register something.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .base.registry import Registry
from .base.source import BRDFSource
from .errors import FileFormatError, SpecError, unknown_choice


@dataclass(frozen=True)
class Format:
    """A file format that opens as a :class:`~brdfactor.base.BRDFSource`.

    Attributes
    ----------
    name : str
        Registry key ("merl", "curet", ...).
    description : str
        One line for ``brdfactor sources``.
    extensions : tuple of str
        Usual file extensions (a hint only: detection is by content).
    sniff : callable(path: Path, head: bytes) -> bool
        True if the file (or folder; then ``head`` is ``b""``) is of this format.
        Must be cheap and must not raise.
    open : callable(path: Path, member: str | None) -> BRDFSource
        Open the file, validating it whole; raise FileFormatError naming the problem.
        ``member`` is only ever given to formats that have ``members``.
    members : callable(path: Path) -> list of str, optional
        Names of the members of a multi-material file (for ``PATH#MEMBER``).
    priority : int
        Higher is tried first (for formats whose sniffers could overlap).
    """

    name: str
    description: str
    extensions: tuple
    sniff: Callable
    open: Callable
    members: Callable | None = None
    priority: int = 0
    reference: str = ""


#: file formats, name -> :class:`Format` (every module of :mod:`brdfactor.formats` lists its ``FORMATS``)
FILE_FORMATS = Registry("file format", discover=("brdfactor.formats", "FORMATS"))
#: analytic models, name -> class (every module of :mod:`brdfactor.models` lists its ``MODELS``)
MODELS = Registry("model", discover=("brdfactor.models", "MODELS"), key=lambda cls: cls.model_name,
                  describe=lambda cls: getattr(cls, "description", "") or (cls.__doc__ or "").strip().split("\n")[0])
#: named presets, name -> (model name, params dict, description) (modules' ``PRESETS`` dicts)
PRESETS = Registry("preset", discover=("brdfactor.models", "PRESETS"), describe=lambda p: p[2])


def formats() -> Registry:
    """All registered formats, name -> :class:`Format`."""
    return FILE_FORMATS


def models() -> Registry:
    """All registered analytic models, name -> class."""
    return MODELS


def presets() -> Registry:
    """Named presets, name -> (model name, params dict, description)."""
    return PRESETS


def make_model(name: str, **params):
    """Instantiate model or preset *name* with *params* (preset values overridden)."""
    ms = models()
    if name in ms:
        return ms[name](**params)
    ps = presets()
    if name in ps:
        base, base_params = ps[name][0], dict(ps[name][1])
        base_params.update(params)
        src = ms[base](**base_params)
        src.name = name
        return src
    raise unknown_choice("model", name, list(ms) + list(ps))


_MODEL_SPEC = re.compile(r"^([A-Za-z][\w\-]*)(?::(.*))?$")


def parse_model_spec(spec: str):
    """``"ggx:alpha=0.2,ks=0.04"`` -> ``("ggx", {"alpha": "0.2", "ks": "0.04"})``."""
    m = _MODEL_SPEC.match(spec.strip())
    if not m:
        raise SpecError(f"not a model spec: {spec!r} (expected MODEL:param=value,...)")
    name, rest = m.group(1), m.group(2)
    params = {}
    if rest:
        for item in rest.split(","):
            item = item.strip()
            if not item:
                continue
            if "=" not in item:
                raise SpecError(f"model spec {spec!r}: {item!r} is not param=value")
            k, v = item.split("=", 1)
            params[k.strip()] = v.strip()
    return name, params


def detect_format(path: str | os.PathLike) -> Format:
    """The format of the file or folder at *path*, detected from its content."""
    path = Path(path)
    head = b""
    if path.is_file():
        try:
            with open(path, "rb") as fh:
                head = fh.read(4096)
        except OSError as exc:
            raise FileFormatError(path, f"cannot read ({exc.strerror})") from None
    for fmt in sorted(formats().values(), key=lambda f: -f.priority):
        try:
            if fmt.sniff(path, head):
                return fmt
        except Exception:  # a sniffer must never decide by crashing
            continue
    known = ", ".join(sorted(formats()))
    raise FileFormatError(path, f"unrecognised file format (known formats: {known})")


def open_source(spec, **params):
    """Open a BRDF source from a spec.

    Parameters
    ----------
    spec : str, os.PathLike or BRDFSource
        * a file or folder path, its format detected from its content;
        * ``PATH#MEMBER`` to pick one member of a multi-material file
          (a CURET sample by number or name: ``abrdf.dat#5``, ``abrdf.dat#leather``);
        * ``MODEL`` or ``MODEL:param=value,...`` for an analytic model or preset
          (``brdfactor sources`` lists them).
    **params
        Extra model parameters (Python API convenience).

    Returns
    -------
    BRDFSource

    Examples
    --------
    >>> src = open_source("ggx:alpha=0.2,kd=0.1/0.2/0.3,ks=0.5")
    >>> src.model_name, src.alpha
    ('ggx', 0.2)
    >>> src.eval([[0.0, 0.0, 1.0]], [[0.0, 0.0, 1.0]]).shape   # (N, 3) RGB, sr^-1
    (1, 3)
    >>> open_source("satin").name
    'satin'
    """
    if isinstance(spec, BRDFSource):
        return spec
    text = os.fspath(spec)
    path, member = Path(text), None
    if not path.exists() and "#" in text:
        head, _, member = text.rpartition("#")
        path = Path(head)
        if not member:
            raise SpecError(f"{text!r}: empty member name after '#'")
    if path.exists():
        fmt = detect_format(path)
        if member is not None and fmt.members is None:
            raise FileFormatError(path, f"a {fmt.name} file holds one material; drop '#{member}'")
        return fmt.open(path, member)
    m = _MODEL_SPEC.match(text.strip())
    if m and (m.group(1) in models() or m.group(1) in presets()):
        name, spec_params = parse_model_spec(text)
        spec_params.update(params)
        return make_model(name, **spec_params)
    if m and ":" not in text and "/" not in text and "." not in text:
        raise unknown_choice("model", m.group(1), list(models()) + list(presets()))
    raise SpecError(f"{text!r}: no such file, and not a model spec "
                    f"(models: {', '.join(sorted(list(models()) + list(presets())))})")
