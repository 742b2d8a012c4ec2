"""Registries of file formats and analytic models, and :func:`open_source`.

Formats and models are discovered from the modules of :mod:`brdfactor.formats`
and :mod:`brdfactor.models` (each a :class:`~brdfactor.base.registry.Registry`): a format
module defines ``FORMATS = [Format(...)]``, a model module ``MODELS = [cls, ...]`` and
optionally ``PRESETS = {name: (model, params, description)}``. Adding a module is all it
takes to register something.
"""
from __future__ import annotations

import errno
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, NamedTuple

from .base.registry import Registry
from .base.source import BRDFSource
from .errors import FileFormatError, SpecError, unknown_choice


class FormatOption(NamedTuple):
    """A reader option of a :class:`Format`, given in a spec as ``PATH?name=value``."""

    values: tuple
    default: str
    help: str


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
    open : callable(path: Path, member: str | None, **options) -> BRDFSource
        Open the file, validating it whole; raise FileFormatError naming the problem.
        ``member`` is only ever given to formats that have ``members``; the keyword
        *options* (strings, already validated) only to formats that have ``options``.
    members : callable(path: Path) -> list of str, optional
        Names of the members of a multi-material file (for ``PATH#MEMBER``).
    priority : int
        Higher is tried first (for formats whose sniffers could overlap).
    reference : str
    options : dict of str -> FormatOption
        Reader options (``PATH?name=value,name2=value2``): allowed values, default, help.
    magic : tuple of bytes
        Leading bytes that claim a file for this format even when its sniffer does not
        recognise it (a damaged file then gets this format's own error message).
    """

    name: str
    description: str
    extensions: tuple
    sniff: Callable
    open: Callable
    members: Callable | None = None
    priority: int = 0
    reference: str = ""
    options: dict = field(default_factory=dict)
    magic: tuple = ()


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
    ps = presets()
    cls = ms.get(name) or (ms.get(ps[name][0]) if name in ps else None)
    valid = [p.name for p in getattr(cls, "PARAMS", ())]
    unknown = [k for k in params if k not in valid]
    if cls is not None and valid and len(unknown) > 8:   # a long list: shortened, one line
        raise SpecError(f"{name}: {len(unknown)} unknown parameters ({', '.join(unknown[:5])}, ...); "
                        f"valid: {', '.join(valid)}")
    if name in ms:
        return ms[name](**params)
    if name in ps:
        base, base_params = ps[name][0], dict(ps[name][1])
        base_params.update(params)
        src = ms[base](**base_params)
        src.name = name
        return src
    raise unknown_choice("model", name, list(ms) + list(ps))


_MODEL_SPEC = re.compile(r"^([A-Za-z][\w\-]*)(?::(.*))?$", re.DOTALL)
#: file names longer than this are shown shortened in error messages
_SHOW = 80


def show_spec(text: str) -> str:
    """*text* quoted for an error message, shortened when long (a 5,000-character spec
    stays a one-line message)."""
    text = str(text)
    if len(text) <= _SHOW:
        return repr(text)
    return f"{text[:60]!r}... ({len(text)} characters)"


def parse_key_values(text: str, what: str, spec: str, form: str = "name=value") -> dict:
    """``"a=1,b=2"`` -> ``{"a": "1", "b": "2"}``; empty items skipped; a key given
    twice or an item without ``=`` is a :class:`SpecError` naming it. The one parser of
    the ``name=value,...`` lists of specs (models, reader options, meshes, environments)."""
    out = {}
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        if "=" not in item:
            raise SpecError(f"{what} {show_spec(spec)}: {show_spec(item)} is not {form}")
        k, v = (x.strip() for x in item.split("=", 1))
        if not k:
            raise SpecError(f"{what} {show_spec(spec)}: {show_spec(item)} has no name before '='")
        if k in out:
            raise SpecError(f"{what} {show_spec(spec)}: {k!r} is given twice "
                            f"({k}={out[k]} and {k}={v}); give each once")
        out[k] = v
    return out


def parse_model_spec(spec: str):
    """``"ggx:alpha=0.2,ks=0.04"`` -> ``("ggx", {"alpha": "0.2", "ks": "0.04"})``.

    A parameter given twice is an error (naming it), not "the last one wins".
    """
    m = _MODEL_SPEC.match(spec.strip())
    if not m:
        raise SpecError(f"not a model spec: {show_spec(spec)} (expected MODEL:param=value,...)")
    name, rest = m.group(1), m.group(2)
    return name, (parse_key_values(rest, "model spec", spec, "param=value") if rest else {})


def parse_reader_options(fmt: Format, text: str | None, spec: str = "") -> dict:
    """The reader options ``name=value,...`` of a ``PATH?OPTIONS`` spec, validated
    against ``fmt.options`` (an unknown name or value lists the valid ones)."""
    if text is None:
        return {}
    spec = spec or text
    given = parse_key_values(text, "reader options of", spec)
    if not given:
        raise SpecError(f"{show_spec(spec)}: nothing after '?' (expected ?name=value,...)")
    valid = fmt.options or {}
    for k, v in given.items():
        if k not in valid:
            have = ("valid: " + ", ".join(n + "={" + "|".join(o.values) + "}" for n, o in valid.items())
                    if valid else "it has none")
            raise SpecError(f"{show_spec(spec)}: the {fmt.name} reader has no option {k!r}; {have}")
        if v not in valid[k].values:
            raise SpecError(f"{show_spec(spec)}: {fmt.name} option {k}={show_spec(v)} is not valid; "
                            f"valid values: {', '.join(valid[k].values)} (default {valid[k].default})")
    return given


def _read_head(path: Path) -> bytes:
    if not path.is_file():
        return b""
    try:
        with open(path, "rb") as fh:
            return fh.read(4096)
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror})") from None


def claimed_format(path: str | os.PathLike, head: bytes | None = None) -> Format | None:
    """The one format that the file's leading bytes (``Format.magic``) or, failing that,
    its extension claim, or None (no format, or several, claim it)."""
    path = Path(path)
    head = _read_head(path) if head is None else head
    fs = list(formats().values())
    for claims in ([f for f in fs if head and any(head.startswith(m) for m in f.magic)],
                   [f for f in fs if path.suffix and path.suffix.lower() in f.extensions]):
        if len(claims) == 1:
            return claims[0]
    return None


def detect_format(path: str | os.PathLike, *, claimed: bool = False) -> Format:
    """The format of the file or folder at *path*, detected from its content.

    With *claimed*, a file that no sniffer recognises but whose magic bytes or extension
    one format claims (:func:`claimed_format`) is given that format, so that opening it
    reports that reader's precise error rather than "unrecognised file format".
    """
    path = Path(path)
    head = _read_head(path)
    for fmt in sorted(formats().values(), key=lambda f: -f.priority):
        try:
            if fmt.sniff(path, head):
                return fmt
        except Exception:  # a sniffer must never decide by crashing
            continue
    fmt = claimed_format(path, head) if claimed and path.is_file() else None
    if fmt is not None:
        return fmt
    known = ", ".join(sorted(formats()))
    raise FileFormatError(path, f"unrecognised file format (known formats: {known})")


def probe_path(text: str) -> str | None:
    """None if *text* names an existing file or folder, else why not, in words
    ("no such file", "file name too long", ...). Never raises."""
    try:
        os.stat(text)
        return None
    except ValueError:
        return "not a valid path (it contains a NUL byte)"
    except OSError as exc:
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            return "no such file"
        if exc.errno == errno.ENAMETOOLONG:
            return "not a valid path (file name too long)"
        return f"cannot access ({exc.strerror})"


def split_file_spec(text: str):
    """``PATH[?OPTIONS][#MEMBER]`` -> ``(path, member, options text)``, or None when
    *text* is no path of an existing file or folder (then it may be a model spec).

    An existing file is taken whole (even if its name holds ``#`` or ``?``). Otherwise a
    trailing ``#MEMBER`` and ``?name=value,...`` (in either order, each at most once,
    neither containing ``/``) are split off until the rest names an existing path.
    """
    base, member, options = text, None, None
    while probe_path(base) is not None:
        i = max(base.rfind("#"), base.rfind("?"))
        if i < 0 or "/" in base[i:] or os.sep in base[i:]:
            return None
        piece, base = base[i + 1:], base[:i]
        if not base:
            return None
        if text[len(base)] == "#":
            if member is not None:
                raise SpecError(f"{show_spec(text)}: two '#MEMBER' parts; give one")
            if not piece.strip():
                raise SpecError(f"{show_spec(text)}: empty member name after '#'")
            member = piece
        else:
            if options is not None:
                raise SpecError(f"{show_spec(text)}: two '?OPTIONS' parts; give the options once, "
                                "separated by commas (?a=1,b=2)")
            options = piece
    if member is None and options is None:
        return Path(text), None, None
    return Path(base), member, options


def open_file(path: str | os.PathLike, member: str | None = None, options: dict | None = None,
              *, spec: str = ""):
    """Open the file or folder *path* (its format detected; *member* of a multi-material
    file; reader *options* as validated by :func:`parse_reader_options`)."""
    path = Path(path)
    try:
        st = path.stat()
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror})") from None
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        raise FileFormatError(path, "not a regular file or folder (a device, FIFO or socket): "
                                    "cannot be read as BRDF data")
    fmt = detect_format(path, claimed=True)
    if member is not None and fmt.members is None:
        raise FileFormatError(path, f"a {fmt.name} file holds one material; drop '#{member}'")
    if isinstance(options, str) or options is None:
        options = parse_reader_options(fmt, options, spec or str(path))
    return fmt.open(path, member, **options) if options else fmt.open(path, member)


def open_source(spec, **params):
    """Open a BRDF source from a spec.

    Parameters
    ----------
    spec : str, os.PathLike or BRDFSource
        * a file or folder path, its format detected from its content;
        * ``PATH#MEMBER`` to pick one member of a multi-material file
          (a CURET sample by number or name: ``abrdf.dat#5``, ``abrdf.dat#leather``);
        * ``PATH?name=value,...`` for reader options (``x.binary?lookup=nearest``,
          ``x.h5?phi_d=raw``; ``brdfactor sources`` lists them), combinable with a
          member as ``PATH?name=value#MEMBER``;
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
    text = os.fsdecode(text) if isinstance(text, bytes) else text
    parts = split_file_spec(text)
    if parts is not None:
        path, member, options = parts
        return open_file(path, member, options, spec=text)
    m = _MODEL_SPEC.match(text.strip())
    if m and (m.group(1) in models() or m.group(1) in presets()):
        name, spec_params = parse_model_spec(text)
        spec_params.update(params)
        return make_model(name, **spec_params)
    why = probe_path(text) or "no such file"
    if m and ":" not in text and "/" not in text and "." not in text and len(text) <= _SHOW:
        raise unknown_choice("model", m.group(1), list(models()) + list(presets()))
    base = re.split(r"[?#]", text, maxsplit=1)[0]
    if ("/" in base or "." in base) and ":" not in base and len(text) <= 4096:
        why = probe_path(base) or why
        raise SpecError(f"{show_spec(base)}: {why} (spec {show_spec(text)})" if base != text
                        else f"{show_spec(text)}: {why}")
    raise SpecError(f"{show_spec(text)}: {why}, and not a model spec "
                    f"(models: {', '.join(sorted(list(models()) + list(presets())))})")
