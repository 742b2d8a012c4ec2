"""Atomic outputs (brdfactor._io): the umask, kept modes, links, and errors that name the
user's path (never the temporary file)."""
from __future__ import annotations

import os
import stat
import zipfile

import numpy as np
import pytest

from brdfactor._io import OutputError, atomic_path, savez_atomic, write_text_atomic
from brdfactor.cli.main import main


@pytest.fixture
def umask():
    old = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002, 0o000])
def test_new_files_respect_the_umask(mask, umask, tmp_path):
    umask(mask)
    write_text_atomic(tmp_path / "a.txt", "x")
    savez_atomic(tmp_path / "b.npz", x=np.zeros(2))
    assert main(["directions", "5", "-o", str(tmp_path / "c.npz")]) == 0
    for name in ("a.txt", "b.npz", "c.npz"):
        assert stat.S_IMODE(os.stat(tmp_path / name).st_mode) == 0o666 & ~mask, name


def test_an_overwritten_file_keeps_its_mode_and_links_are_kept(umask, tmp_path):
    umask(0o022)
    p = tmp_path / "f.npz"
    p.write_bytes(b"old")
    os.chmod(p, 0o640)
    savez_atomic(p, x=np.zeros(2))
    assert stat.S_IMODE(os.stat(p).st_mode) == 0o640
    link = tmp_path / "link.npz"
    link.symlink_to(p.name)
    savez_atomic(link, y=np.ones(3))
    assert link.is_symlink()
    with np.load(p, allow_pickle=False) as z:
        assert list(z.files) == ["y"]


def test_a_failed_write_leaves_nothing_and_names_the_users_path(tmp_path):
    out = tmp_path / "out.txt"
    out.write_text("old")
    with pytest.raises(OutputError, match=f"^{out}: write failed"):
        with atomic_path(out) as tmp:
            raise OSError(28, "No space left on device", str(tmp))
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]
    with pytest.raises(ValueError):           # not an output error: passes through unchanged
        with atomic_path(out):
            raise ValueError("boom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_uncompressed_is_the_eval_default(tmp_path):
    assert main(["eval", "lambert", "--pairs", "2000", "-o", str(tmp_path / "u.npz")]) == 0
    assert main(["eval", "lambert", "--pairs", "2000", "-o", str(tmp_path / "c.npz"), "--compress"]) == 0
    with zipfile.ZipFile(tmp_path / "u.npz") as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_STORED}
    with zipfile.ZipFile(tmp_path / "c.npz") as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_DEFLATED}
    with np.load(tmp_path / "u.npz", allow_pickle=False) as a, np.load(tmp_path / "c.npz") as b:
        np.testing.assert_array_equal(a["f"], b["f"])
