"""Mitsuba ``tensor_file`` container: whole-file validation, reading and writing.

Layout (little-endian), as written by Mitsuba and the RGL material database
(Dupuy & Jakob, "An Adaptive Parameterization for Efficient Material Acquisition
and Rendering", SIGGRAPH Asia 2018)::

    char[12]  "tensor_file\\0"
    uint8[2]  version = (1, 0)
    uint32    n_fields
    n_fields times:
        uint16  name_len, char[name_len] name,
        uint16  ndim, uint8 dtype, uint64 offset, uint64 shape[ndim]
    raw C-order array data at each field's byte offset

dtype codes: 1 u8, 2 i8, 3 u16, 4 i16, 5 u32, 6 i32, 7 u64, 8 i64, 9 f16, 10 f32, 11 f64.

:func:`read_tensor_file` checks everything before a single array is used (magic,
version, a field table that fits in the file, sane names/ranks/dtypes, each
field's byte range inside the file and outside the table, no overlaps) and raises
:class:`~brdfactor.errors.FileFormatError` naming the problem.
"""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from ..errors import FileFormatError

MAGIC = b"tensor_file\0"
VERSION = (1, 0)
#: tensor_file dtype code -> numpy dtype (little-endian)
DTYPES = {1: "u1", 2: "i1", 3: "<u2", 4: "<i2", 5: "<u4", 6: "<i4", 7: "<u8", 8: "<i8",
          9: "<f2", 10: "<f4", 11: "<f8"}
_CODES = {np.dtype(v).str: k for k, v in DTYPES.items()}
_CODES.update({"|u1": 1, "|i1": 2})
#: sanity limits on the field table
MAX_FIELDS = 4096
MAX_NDIM = 16
_HEADER = 12 + 2 + 4


def sniff(head: bytes) -> bool:
    """True if *head* (the first bytes of a file) starts with the tensor_file magic."""
    return head[:12] == MAGIC


def read_tensor_file(path, data: bytes | None = None) -> dict:
    """Read and validate a whole tensor file.

    Parameters
    ----------
    path : str or os.PathLike
        The file (named in errors; read unless *data* is given).
    data : bytes, optional
        The file's content, if already read.

    Returns
    -------
    fields : dict
        name -> numpy array of the stored dtype and shape (a read-only view of
        *data*, native byte order not guaranteed: copy with ``astype`` before use).

    Raises
    ------
    FileFormatError
        Anything wrong with the container, named.
    """
    path = Path(path)
    if data is None:
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise FileFormatError(path, f"cannot read ({exc.strerror})") from None
    n_fields = _check_header(path, data)
    table, header_end = _field_table(path, data, n_fields)
    return _field_arrays(path, data, table, header_end)


def _check_header(path: Path, data: bytes) -> int:
    """Check the magic and version; the number of fields."""
    size = len(data)
    if size < _HEADER:
        raise FileFormatError(path, f"too short for a tensor_file header ({size} bytes < {_HEADER}); truncated?")
    if data[:12] != MAGIC:
        raise FileFormatError(path, f"not a tensor_file (magic is {data[:12]!r}, expected {MAGIC!r})")
    version = (data[12], data[13])
    if version != VERSION:
        raise FileFormatError(path, f"unsupported tensor_file version {version[0]}.{version[1]} (expected 1.0)")
    (n_fields,) = struct.unpack_from("<I", data, 14)
    if n_fields == 0:
        raise FileFormatError(path, "tensor_file has no fields")
    if n_fields > MAX_FIELDS:
        raise FileFormatError(path, f"field count {n_fields} is not sane (> {MAX_FIELDS}); damaged header")
    return n_fields


def _field_table(path: Path, data: bytes, n_fields: int):
    """``(table, end)``: ``(name, code, offset, shape, nbytes)`` of each field, and the
    byte where the table ends."""
    pos = _HEADER
    table = []
    for k in range(n_fields):
        entry, pos = _table_entry(path, data, pos, k)
        if any(t[0] == entry[0] for t in table):
            raise FileFormatError(path, f"field {entry[0]!r} appears twice in the field table")
        table.append(entry)
    return table, pos


def _table_entry(path: Path, data: bytes, pos: int, k: int):
    """Field table entry *k*, starting at byte *pos*: ``(entry, position after it)``."""
    def need(nbytes, what):
        if pos + nbytes > len(data):
            raise FileFormatError(path, f"field table entry {k} ({what}) runs past the end of the "
                                        f"file at byte {pos}; truncated?")
    need(2, "name length")
    (name_len,) = struct.unpack_from("<H", data, pos)
    pos += 2
    if name_len == 0:
        raise FileFormatError(path, f"field table entry {k} has an empty name")
    need(name_len, "name")
    raw = data[pos:pos + name_len]
    pos += name_len
    try:
        name = raw.decode("ascii")
    except UnicodeDecodeError:
        raise FileFormatError(path, f"field table entry {k} has a non-ASCII name {raw!r}") from None
    if not name.isprintable():
        raise FileFormatError(path, f"field table entry {k} has an unprintable name {name!r}")
    need(2 + 1 + 8, f"header of field {name!r}")
    ndim, code, offset = struct.unpack_from("<HBQ", data, pos)
    pos += 11
    if code not in DTYPES:
        raise FileFormatError(path, f"field {name!r} has unknown dtype code {code} (valid: 1..11)")
    if ndim > MAX_NDIM:
        raise FileFormatError(path, f"field {name!r} has rank {ndim} (> {MAX_NDIM}); damaged header")
    need(8 * ndim, f"shape of field {name!r}")
    shape = struct.unpack_from(f"<{ndim}Q", data, pos)
    pos += 8 * ndim
    count = 1
    for s in shape:
        count *= int(s)
    nbytes = count * np.dtype(DTYPES[code]).itemsize
    return (name, code, int(offset), tuple(int(s) for s in shape), nbytes), pos


def _field_arrays(path: Path, data: bytes, table: list, header_end: int) -> dict:
    """name -> array view of each field, its byte range checked inside the file, after
    the table and overlapping no other field."""
    size = len(data)
    spans = []
    fields = {}
    for name, code, offset, shape, nbytes in table:
        if nbytes == 0:
            fields[name] = np.zeros(shape, dtype=DTYPES[code])
            continue
        if offset < header_end:
            raise FileFormatError(path, f"field {name!r} starts at byte {offset}, inside the field table "
                                        f"(which ends at byte {header_end})")
        if offset + nbytes > size:
            raise FileFormatError(path, f"field {name!r} (shape {shape}, {nbytes} bytes at offset {offset}) "
                                        f"runs past the end of the file ({size} bytes); truncated?")
        spans.append((offset, offset + nbytes, name))
        arr = np.frombuffer(data, dtype=DTYPES[code], count=nbytes // np.dtype(DTYPES[code]).itemsize,
                            offset=offset)
        fields[name] = arr.reshape(shape)
    spans.sort()
    for (a0, a1, an), (b0, b1, bn) in zip(spans, spans[1:]):
        if b0 < a1:
            raise FileFormatError(path, f"fields {an!r} and {bn!r} overlap in the file "
                                        f"(bytes {a0}-{a1} and {b0}-{b1})")
    return fields


def encode_tensor_file(fields: dict, *, align: int = 8) -> bytes:
    """Serialise ``name -> array`` as a tensor_file (the inverse of :func:`read_tensor_file`).

    Arrays are stored C-order, little-endian, each at an offset aligned to *align* bytes.
    """
    arrays = []
    for name, a in fields.items():
        a = np.ascontiguousarray(a)
        dt = a.dtype.newbyteorder("<") if a.dtype.itemsize > 1 else a.dtype
        key = dt.str
        if key not in _CODES:
            raise TypeError(f"field {name!r}: dtype {a.dtype} has no tensor_file code")
        arrays.append((name.encode("ascii"), _CODES[key], a.astype(dt, copy=False)))
    head = bytearray(MAGIC + bytes(VERSION) + struct.pack("<I", len(arrays)))
    table_len = sum(2 + len(n) + 11 + 8 * a.ndim for n, _, a in arrays)
    pos = len(head) + table_len
    blobs = []
    for n, code, a in arrays:
        pos += (-pos) % align
        head += struct.pack("<H", len(n)) + n + struct.pack("<HBQ", a.ndim, code, pos)
        head += struct.pack(f"<{a.ndim}Q", *a.shape)
        blobs.append((pos, a.tobytes()))
        pos += a.nbytes
    out = bytearray(head)
    for off, blob in blobs:
        out += b"\0" * (off - len(out))
        out += blob
    return bytes(out)
