"""Every registered file format behaves as the registry promises: described, and a sniffer
that is cheap and never decides by crashing — on any hostile file (registry-driven, so a
new format module is checked the moment it exists)."""
from __future__ import annotations

import pytest

from brdfactor.errors import FileFormatError, SpecError
from brdfactor.registry import FILE_FORMATS, Format, detect_format, open_source

HOSTILE = {
    "empty.bin": b"",
    "zeros.bin": bytes(4096),
    "text.txt": b"theta_i,phi_i,theta_o,phi_o,f\n1,2,3\n",
    "binary.bin": bytes(range(256)) * 16,
    "truncated.bfac": b"BRDFACTOR\0\x01",
    "fake.h5": b"\x89HDF\r\n\x1a\n" + bytes(64),
    "fake.npz": b"PK\x03\x04" + bytes(32),
}


@pytest.mark.parametrize("name", FILE_FORMATS.choices)
def test_format_is_described(name):
    fmt = FILE_FORMATS[name]
    assert isinstance(fmt, Format) and fmt.name == name
    assert fmt.description and fmt.extensions and all(e.startswith(".") or e.startswith("(") for e in fmt.extensions)
    assert FILE_FORMATS.describe(name) == fmt.description


@pytest.mark.parametrize("name", FILE_FORMATS.choices)
def test_sniffer_never_raises_on_hostile_files(name, tmp_path):
    fmt = FILE_FORMATS[name]
    for fname, data in HOSTILE.items():
        path = tmp_path / fname
        path.write_bytes(data)
        assert fmt.sniff(path, data[:4096]) in (True, False)
    assert fmt.sniff(tmp_path, b"") in (True, False)  # a folder


@pytest.mark.parametrize("fname", sorted(HOSTILE))
def test_hostile_files_give_a_clear_error(fname, tmp_path):
    path = tmp_path / fname
    path.write_bytes(HOSTILE[fname])
    with pytest.raises((FileFormatError, SpecError)) as exc:
        open_source(str(path))
    assert str(path) in str(exc.value) or fname in str(exc.value)


def test_unknown_format_lists_the_known_ones(tmp_path):
    path = tmp_path / "x.xyz"
    path.write_bytes(b"hello")
    with pytest.raises(FileFormatError, match=", ".join(sorted(FILE_FORMATS))):
        detect_format(path)
