"""Atomic output: a file is either written whole or not at all."""
from __future__ import annotations

import contextlib
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from .errors import FileFormatError


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None):
    """Yield a temporary path beside *path*; rename it onto *path* on success.

    On any exception the temporary file is removed and *path* is untouched, so a
    failure never leaves a half-written output.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix if suffix is None else suffix
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix + ".tmp" if suffix else ".tmp",
                               dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write *data* to *path* atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write *text* (UTF-8) to *path* atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))


def savez_atomic(path: str | os.PathLike, **arrays) -> None:
    """``numpy.savez_compressed`` to *path*, atomically (no pickles: plain arrays only)."""

    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)


def load_npz(path: str | os.PathLike):
    """Load a user ``.npz`` safely (``allow_pickle=False``), naming the file on failure."""

    path = Path(path)
    if not path.is_file():
        raise FileFormatError(path, "no such file")
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise FileFormatError(path, f"not a readable .npz archive ({exc})") from None
    except ValueError as exc:  # object arrays need pickles: refused
        raise FileFormatError(path, f"contains data that needs pickle, refused ({exc})") from None
