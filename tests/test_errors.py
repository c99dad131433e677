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


def test_atomic_write_into_a_folder_that_cannot_be_made_is_an_input_error(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(InputError) as e:
        with atomic_write(blocker / "sub" / "out.bvh", "w") as f:
            f.write("never")
    assert str(e.value) == f"{blocker / 'sub' / 'out.bvh'}: cannot write: {blocker} is a file, not a folder"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


@pytest.mark.parametrize("argv", [
    ["retarget", "{bvh}", "--onto", "{bvh}", "--map", "{map}", "-o", "{out}/x.bvh"],
    ["transition", "{bvh}", "{bvh}", "--map", "{map}", "--length", "0.5", "-o", "{out}/x.bvh"],
    ["render", "{bvh}", "--frames", "2", "--size", "64x36", "-q", "-o", "{out}/x.mp4"],
    ["render", "{bvh}", "--frames", "2", "--size", "64x36", "-q", "-o", "{out}/frames"],
    ["demo", "--headless", "--size", "64x36", "-o", "{out}/demo"],
])
def test_cli_output_under_a_file_is_one_line_exit_2(tmp_path, capsys, argv):
    """An output path whose folder is a file: one line naming the output, exit 2,
    nothing written (these used to end in a FileExistsError traceback)."""
    from morphplayer.cli import main
    from morphplayer.core.correspondence import identity_mapping
    from morphplayer.io.bvh import read_bvh
    from morphplayer.io.mapfile import write_mapfile
    from tests.conftest import data_file
    bvh = data_file("bvh/02_01.bvh")
    mp = tmp_path / "id.json"
    write_mapfile(mp, identity_mapping(read_bvh(bvh).skeleton))
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    args = [a.format(bvh=bvh, map=mp, out=blocker) for a in argv]
    rc = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith(f"morphplayer: {blocker}/") and "is a file, not a folder" in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocker", "id.json"]
