"""Atomic output: a file is either written whole or not at all.

* A regular file (new or existing) is written to a hidden temporary file beside it and
  renamed onto it: a failure leaves no half-written output and the old file untouched.
  New files get the usual mode ``0666 & ~umask``; an overwritten file keeps its mode. A
  symbolic link is followed (the file it points to is replaced, the link kept).
* A character device or FIFO (``/dev/null``, ``/dev/stdout``, a named pipe) is *written
  through*: the data goes to the device, which is never replaced by a regular file. A
  write error there (``ENOSPC`` on ``/dev/full``; a FIFO nobody reads) is an
  :class:`OutputError`.
* A folder, block device or socket is refused.

Every error names the path the user gave, never the temporary file.
"""
from __future__ import annotations

import contextlib
import errno
import os
import shutil
import stat
import tempfile
from pathlib import Path

import numpy as np

from .errors import BRDFactorError, FileFormatError


class OutputError(BRDFactorError):
    """An output that cannot be written; the message names the path the user gave."""

    def __init__(self, path, problem: str):
        self.path = os.fspath(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

    def __str__(self) -> str:
        shown = self.path if len(self.path) <= 200 else f"{self.path[:60]}... ({len(self.path)} characters)"
        return f"{shown}: {self.problem}"


def _umask() -> int:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _why(exc: BaseException) -> str:
    if isinstance(exc, OSError):
        return exc.strerror or str(exc)
    return str(exc)


def _target(path: Path):
    """``(path to write, its stat or None)``; refuses what must not be written."""
    try:
        real = Path(os.path.realpath(path)) if path.is_symlink() else path
        st = os.stat(real)
    except FileNotFoundError:
        return real, None
    except ValueError:
        raise OutputError(path, "not a valid path (it contains a NUL byte)") from None
    except OSError as exc:
        if exc.errno == errno.ENOTDIR:
            raise OutputError(path, "cannot write: a parent of it is a file, not a folder") from None
        raise OutputError(path, f"cannot write ({_why(exc)})") from None
    if stat.S_ISDIR(st.st_mode):
        raise OutputError(path, "is a folder; give a file name")
    if stat.S_ISREG(st.st_mode) or stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
        return real, st
    raise OutputError(path, "is a block device or socket: refused (not a file to write)")


def check_output_path(path: str | os.PathLike) -> None:
    """Refuse early (before any work) an output *path* that :func:`atomic_path` would
    refuse: a folder, a block device or socket, a parent that is a file, an invalid path."""
    given = Path(path)
    dest, st = _target(given)
    if st is None:
        parent = dest.parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if parent.exists() and not parent.is_dir():
            raise OutputError(given, f"cannot write: {parent} is a file, not a folder")


def _make_parent(path: Path, given: Path) -> None:
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(given, f"cannot write: {parent} is a file, not a folder") from None
    except NotADirectoryError:
        raise OutputError(given, "cannot write: a parent of it is a file, not a folder") from None
    except OSError as exc:
        raise OutputError(given, f"cannot create its folder {parent} ({_why(exc)})") from None


def _write_through(tmp: Path, dest: Path, given: Path) -> None:
    """Copy the finished *tmp* into the character device or FIFO *dest*."""
    flags = os.O_WRONLY | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(dest, flags)   # non-blocking: a FIFO without a reader fails (ENXIO), not hangs
    except OSError as exc:
        why = "no process is reading this FIFO" if exc.errno == errno.ENXIO else _why(exc)
        raise OutputError(given, f"cannot write ({why})") from None
    try:
        os.set_blocking(fd, True)
        out = open(fd, "wb")   # owns fd from here
    except OSError as exc:
        os.close(fd)
        raise OutputError(given, f"cannot write ({_why(exc)})") from None
    try:
        with out, open(tmp, "rb") as src:
            shutil.copyfileobj(src, out, 1 << 20)
    except OSError as exc:
        raise OutputError(given, f"write failed ({_why(exc)})") from None


def _is_ours(exc: OSError, tmp: Path) -> bool:
    """True for an error of writing the temporary file (named by it, or by nothing)."""
    names = [n for n in (exc.filename, getattr(exc, "filename2", None)) if n is not None]
    return not names or any(os.fspath(n).startswith(str(tmp)) for n in names)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None):
    """Yield a temporary path; on success it becomes *path* (see the module docstring).

    On any exception the temporary file is removed and *path* is untouched, so a
    failure never leaves a half-written output. ``OSError`` of writing the temporary
    file is re-raised as :class:`OutputError` naming *path*.
    """
    given = Path(path)
    dest, st = _target(given)
    through = st is not None and not stat.S_ISREG(st.st_mode)
    suffix = dest.suffix if suffix is None else suffix
    suffix = (suffix[:16] + ".tmp") if suffix else ".tmp"
    if through:
        folder = tempfile.mkdtemp(prefix=".brdfactor-out.")
        tmp = Path(folder) / f"out{suffix}"
    else:
        _make_parent(dest, given)
        folder = None
        try:
            fd, name = tempfile.mkstemp(prefix=f".{dest.name[:40]}.", suffix=suffix, dir=dest.parent)
        except OSError as exc:
            raise OutputError(given, f"cannot write ({_why(exc)})") from None
        os.close(fd)
        tmp = Path(name)
        mode = stat.S_IMODE(st.st_mode) if st is not None else 0o666 & ~_umask()
        with contextlib.suppress(OSError):
            os.chmod(tmp, mode)
    try:
        try:
            yield tmp
        except OSError as exc:
            if not _is_ours(exc, tmp):
                raise
            raise OutputError(given, f"write failed ({_why(exc)})") from None
        if through:
            _write_through(tmp, dest, given)
        else:
            try:
                os.replace(tmp, dest)
            except OSError as exc:
                raise OutputError(given, f"cannot write ({_why(exc)})") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write *data* to *path* atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write *text* (UTF-8) to *path* atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))


def savez_atomic(path: str | os.PathLike, *, compress: bool = True, **arrays) -> None:
    """Save *arrays* as ``.npz`` to *path*, atomically (no pickles: plain arrays only).

    ``compress=True`` (default) is ``numpy.savez_compressed``; ``False`` stores the
    arrays uncompressed (``numpy.savez``), several times faster for data that does not
    compress, such as random floats.
    """
    save = np.savez_compressed if compress else np.savez
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            save(fh, **arrays)


def path_exists(path) -> bool:
    """``Path(path).exists()``, False for names the OS refuses (too long, NUL bytes, ...)."""
    try:
        return Path(path).exists()
    except (OSError, ValueError):
        return False


def require_regular_file(path, what: str = "a file") -> Path:
    """*path* as a Path if it is an existing regular file; else a :class:`FileFormatError`
    (no such file, a folder, or a device/FIFO/socket, which could block or never end)."""
    path = Path(path)
    try:
        st = path.stat()
    except (OSError, ValueError):
        raise FileFormatError(path, "no such file") from None
    if not stat.S_ISREG(st.st_mode):
        raise FileFormatError(path, f"is a folder, not {what}" if stat.S_ISDIR(st.st_mode)
                              else "not a regular file (a device, FIFO or socket): refused")
    return path


def load_npz(path: str | os.PathLike):
    """Load a user ``.npz`` safely (``allow_pickle=False``), naming the file on failure."""

    path = require_regular_file(path, "an .npz file")
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except ValueError as exc:
        if "pickle" in str(exc):  # object arrays need pickles: refused
            raise FileFormatError(path, f"contains data that needs pickle, refused ({exc})") from None
        raise FileFormatError(path, f"not a readable .npz archive ({exc})") from None
    except MemoryError:
        raise FileFormatError(path, "an array in it is too large to load into memory") from None
    except Exception as exc:  # noqa: BLE001 - BadZipFile, zlib.error, EOFError, OSError ...
        raise FileFormatError(path, f"not a readable .npz archive ({type(exc).__name__}: {exc})") from None
