"""Output problems of the corpus (issue 15): each gives one line naming the
output and leaves nothing under its final name.

A full disk is a real 64 KiB tmpfs where this runs as root and may mount one;
elsewhere the same tests make the device fail with ENOSPC through
monkeypatching (``os.fsync`` / ffmpeg), so they run everywhere.
"""
import errno
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from tests.fuzz.cases import bvh_text, check_promise, identity_map

pytestmark = pytest.mark.filterwarnings("ignore")


@pytest.fixture
def inputs(tmp_path):
    src = tmp_path / "in" / "walk.bvh"
    src.parent.mkdir()
    src.write_text(bvh_text(frames=np.random.default_rng(0).uniform(-20, 20, (30, 9))))
    mp = tmp_path / "in" / "id.json"
    mp.write_text(identity_map(["Hips", "J1"]))
    return src, mp


def _mount(path, opts):
    # MORPHPLAYER_TEST_NO_MOUNT=1 runs the fallbacks where mounting works too.
    if os.environ.get("MORPHPLAYER_TEST_NO_MOUNT") or os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True)
    return r.returncode == 0


@pytest.fixture
def small_fs(tmp_path):
    """A 64 KiB file system, or None where none can be mounted."""
    d = tmp_path / "small"
    d.mkdir()
    ok = _mount(d, "size=64k")
    yield d if ok else None
    if ok:
        subprocess.run(["umount", "-l", str(d)], capture_output=True)


@pytest.fixture
def readonly_dir(tmp_path):
    """A folder nothing can be written in: a read-only tmpfs as root, else mode 0555."""
    d = tmp_path / "ro"
    d.mkdir()
    mounted = _mount(d, "ro,size=64k")
    if not mounted:
        if os.geteuid() == 0:
            pytest.skip("root ignores folder permissions and no read-only tmpfs could be mounted")
        d.chmod(0o555)
    yield d
    if mounted:
        subprocess.run(["umount", "-l", str(d)], capture_output=True)
    else:
        d.chmod(0o755)


def _commands(src, mp, out_dir):
    return [["retarget", src, "--onto", src, "--map", mp, "-o", out_dir / "r.bvh"],
            ["transition", src, src, "--map", mp, "--length", "0.2", "-o", out_dir / "t.bvh"],
            ["map", "suggest", src, src, "-o", out_dir / "m.json"],
            ["render", src, "--frames", "3", "--size", "32x18", "-q", "-o", out_dir / "v.mp4"],
            ["render", src, "--frames", "3", "--size", "32x18", "-q", "-o", out_dir / "frames"]]


def _left(folder):
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


def test_read_only_folder(inputs, readonly_dir):
    src, mp = inputs
    for argv in _commands(src, mp, readonly_dir):
        rc, lines = check_promise(argv)
        assert rc == 2 and str(argv[-1]) in lines[0] and "cannot write" in lines[0], (argv, lines)
        assert _left(readonly_dir) == []


def test_onto_an_existing_folder(inputs, tmp_path):
    src, mp = inputs
    for argv in _commands(src, mp, tmp_path)[:4]:
        argv[-1].mkdir()
        (argv[-1] / "keep.txt").write_text("x")
        rc, lines = check_promise(argv)
        assert rc == 2 and lines[0].startswith(f"morphplayer: {argv[-1]}: ") and "folder" in lines[0], lines
        assert _left(argv[-1]) == ["keep.txt"]


def test_full_disk(inputs, small_fs, tmp_path, monkeypatch):
    src, mp = inputs
    folder = small_fs
    if folder is None:   # no tmpfs: the device fails the same way through fsync
        import morphplayer.errors as errors
        folder = tmp_path / "full"
        folder.mkdir()

        def full(fd):
            raise OSError(errno.ENOSPC, "No space left on device")
        monkeypatch.setattr(errors.os, "fsync", full)
    big = folder.parent / "big.bvh"
    big.write_text(bvh_text(frames=np.random.default_rng(1).uniform(-20, 20, (4000, 9))))  # > 64 KiB out
    argv = ["retarget", big, "--onto", src, "--map", mp, "-o", folder / "r.bvh"]
    rc, lines = check_promise(argv, outputs=[folder / "r.bvh"])
    assert rc == 2 and lines[0] == f"morphplayer: {folder / 'r.bvh'}: cannot write: no space left on the device"
    assert _left(folder) == []
    if small_fs is not None:   # real ffmpeg on a real full disk, with and without the contact sheet
        for extra in ([], ["--no-contact-sheet"]):
            argv = ["render", big, "--frames", "400", "--size", "320x180", "-q", *extra, "-o", folder / "v.mp4"]
            rc, lines = check_promise(argv, seconds=300, outputs=[folder / "v.mp4"])
            assert rc == 2 and "no space left" in lines[0].lower() or "No space" in lines[0], lines
            assert _left(folder) == []
        argv = ["render", big, "--frames", "200", "--size", "320x180", "-q", "-o", folder / "frames"]
        rc, lines = check_promise(argv, seconds=300)
        assert rc == 2 and "no space left" in lines[0], lines
        assert _left(folder) == []


def _fake_ffmpeg(tmp_path, body):
    exe = tmp_path / "fake_ffmpeg"
    exe.write_text(f"#!{sys.executable}\nimport sys\nout = sys.argv[-1]\nsys.stdin.buffer.read()\n{body}\n")
    exe.chmod(0o755)
    return str(exe)


@pytest.mark.skipif(sys.platform == "win32", reason="a script as ffmpeg needs a POSIX shebang")
@pytest.mark.parametrize("body, says", [
    ("open(out, 'wb').write(b'\\0\\0\\0\\x10mdat' + bytes(8))\nsys.stderr.write('[out#0/mp4 @ 0x1] Error closing file: No space left on device\\n')\nsys.exit(1)",
     "cannot write the MP4: Error closing file: No space left on device"),
    ("open(out, 'wb').write(b'\\0\\0\\0\\x10mdat' + bytes(8))", "has no moov index"),
    ("open(out, 'wb').write(b'\\0\\0\\1\\0moov')", "runs past the end"),
])
def test_encoder_errors_fail_the_run_and_leave_nothing(inputs, tmp_path, monkeypatch, body, says):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", lambda: _fake_ffmpeg(tmp_path, body))
    src, _ = inputs
    out = tmp_path / "o" / "v.mp4"
    for extra in ([], ["--no-contact-sheet"]):
        rc, lines = check_promise(["render", src, "--frames", "3", "--size", "32x18", "-q", *extra, "-o", out])
        assert rc == 2 and says in lines[0] and str(out) in lines[0], lines
        assert _left(out.parent) == []


def test_retarget_onto_its_own_source_is_refused(inputs):
    src, mp = inputs
    before = src.read_bytes()
    for argv in (["retarget", src, "--onto", src, "--map", mp, "-o", src],
                 ["retarget", src, "--onto", src, "--map", mp, "-o", src.parent / "." / src.name],
                 ["transition", src, src, "--map", mp, "-o", src]):
        rc, lines = check_promise(argv)
        assert rc == 2 and "refusing to overwrite" in lines[0], lines
    assert src.read_bytes() == before


def test_orphan_temporaries_of_killed_runs_are_cleaned(inputs, tmp_path):
    src, mp = inputs
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    orphan = out / f".r.bvh.{dead.pid}.k3j_x9.tmp"
    live = out / f".r.bvh.{os.getppid()}.abc.tmp"      # a running process's: kept
    other = out / ".notes.tmp"                          # not our pattern: kept
    for p in (orphan, live, other):
        p.write_text("x")
    import morphplayer.errors as errors
    errors._cleaned.discard(os.path.abspath(out))
    rc, lines = check_promise(["retarget", src, "--onto", src, "--map", mp, "-o", out / "r.bvh"])
    assert rc == 0
    assert _left(out) == sorted([live.name, other.name, "r.bvh"])
