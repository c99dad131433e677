"""atomic_write and safe_child_path: the guarantees every output and asset path relies on."""
import os
import stat

import pytest

from morphplayer.errors import InputError, atomic_write, safe_child_path


def test_atomic_write_replaces_and_has_normal_permissions(tmp_path):
    p = tmp_path / "out.txt"
    p.write_text("old")
    with atomic_write(p, "w") as f:
        f.write("new")
    assert p.read_text() == "new"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask


def test_atomic_write_failure_keeps_old_file_and_no_temp(tmp_path):
    p = tmp_path / "out.txt"
    p.write_text("old")
    with pytest.raises(ValueError):
        with atomic_write(p, "w") as f:
            f.write("half")
            raise ValueError("boom")
    assert p.read_text() == "old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["out.txt"]


@pytest.mark.parametrize("uri", ["../x.bin", "a/../../x.bin", "/etc/passwd", "C:/x.bin", "\\\\server\\x"])
def test_safe_child_path_refuses_escapes(tmp_path, uri):
    with pytest.raises(InputError, match="absolute|escapes"):
        safe_child_path(tmp_path, uri, tmp_path / "scene.json")


def test_safe_child_path_allows_inside(tmp_path):
    assert safe_child_path(tmp_path, "sub/../a.bin", "s") == (tmp_path / "a.bin").resolve()
