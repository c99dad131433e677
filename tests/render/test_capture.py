"""``morphplayer render``: PNG sequence, MP4, contact sheet, --golden, bad input."""
from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from morphplayer.cli import main
from morphplayer.render.png import encode_png
from morphplayer.resources import assets_dir

from tests.conftest import data_file

ROOT = Path(__file__).resolve().parents[2]


def _fox():
    return f"{data_file('gltf/Fox.glb')}#Walk"


def _run(argv, capsys):
    rc = main(argv)
    return rc, capsys.readouterr().err


def test_png_sequence_and_contact_sheet(gl_ctx, tmp_path, capsys):
    out = tmp_path / "frames"
    rc, err = _run(["render", _fox(), "-o", str(out), "--size", "96x64", "--frames", "7", "-q"], capsys)
    assert rc == 0, err
    names = sorted(p.name for p in out.iterdir())
    assert names == ["contact_sheet.png"] + [f"frame_{i:05d}.png" for i in range(7)]
    imgs = [np.asarray(Image.open(out / f"frame_{i:05d}.png")) for i in range(7)]
    assert all(im.shape == (64, 96, 3) for im in imgs)
    # The fox walks: consecutive frames differ, and the image is not blank.
    assert not np.array_equal(imgs[0], imgs[3]) and imgs[0].std() > 5
    sheet = Image.open(out / "contact_sheet.png")
    assert sheet.width > 96 * 3 and sheet.height > 64
    assert not any(p.name.endswith(".tmp") for p in out.iterdir())


def test_frames_are_top_row_first(gl_ctx, tmp_path, capsys):
    """Sky (bluish, bright) at the top, ground below: the GL bottom-up rows
    were flipped exactly once."""
    out = tmp_path / "f"
    assert _run(["render", _fox(), "-o", str(out), "--size", "64x48", "--frames", "1", "-q",
                 "--no-contact-sheet"], capsys)[0] == 0
    im = np.asarray(Image.open(out / "frame_00000.png")).astype(int)
    top, bottom = im[0].mean(0), im[-1].mean(0)
    assert top[2] > top[0] + 10          # sky: blue over red
    assert abs(bottom[2] - bottom[0]) < 10  # ground: grey


def test_golden_pass_and_fail(gl_ctx, tmp_path, capsys):
    gold = tmp_path / "gold"
    args = ["render", _fox(), "--size", "96x64", "--frames", "3", "-q", "--no-contact-sheet"]
    assert _run(args + ["-o", str(gold)], capsys)[0] == 0
    rc, err = _run(args + ["-o", str(tmp_path / "again"), "--golden", str(gold)], capsys)
    assert rc == 0, err
    # Tamper with one golden frame: that frame fails, exit status 1, a diff image.
    p = gold / "frame_00001.png"
    im = np.asarray(Image.open(p)).copy()
    im[10:40, 20:60] = (255, 0, 255)
    p.write_bytes(encode_png(im))
    out = tmp_path / "third"
    rc, err = _run(args + ["-o", str(out), "--golden", str(gold)], capsys)
    assert rc == 1
    assert "1 of 3 frames differ" in err and "frame 1" in err
    assert sorted(x.name for x in (out / "diff").iterdir()) == ["frame_00001.png"]


def test_mp4(gl_ctx, tmp_path, capsys):
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "fox.mp4"
    rc, err = _run(["render", _fox(), "-o", str(out), "--size", "98x64", "--frames", "12", "--fps", "24", "-q"],
                   capsys)
    assert rc == 0, err
    data = out.read_bytes()
    assert data[4:8] == b"ftyp" and len(data) > 1000
    assert (tmp_path / "fox.contact.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fox.contact.png", "fox.mp4"]  # no temporaries left
    import imageio_ffmpeg
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = list(reader)
    assert meta["size"] == (98, 64) and len(frames) == 12 and meta["fps"] == pytest.approx(24)


def test_bvh_scene_draws_skeleton(gl_ctx, tmp_path, capsys):
    out = tmp_path / "bvh"
    rc, err = _run(["render", str(data_file("bvh/02_01.bvh")), "-o", str(out), "--size", "64x48",
                    "--frames", "2", "-q", "--no-contact-sheet"], capsys)
    assert rc == 0, err
    im = np.asarray(Image.open(out / "frame_00000.png")).astype(int)
    # The skeleton's orange bones are somewhere in the picture.
    assert np.any((im[..., 0] > 150) & (im[..., 0] - im[..., 2] > 60))


def test_demo_scene_mp4_from_readme_command(gl_ctx, tmp_path, capsys):
    pytest.importorskip("imageio_ffmpeg")
    scene = assets_dir() / "demo.scene.json"
    if not scene.exists():
        pytest.skip("assets not generated yet")
    out = tmp_path / "demo.mp4"
    rc, err = _run(["render", str(scene), "-o", str(out), "--size", "160x90", "--frames", "10", "-q"], capsys)
    assert rc == 0, err
    assert out.stat().st_size > 1000 and (tmp_path / "demo.contact.png").exists()


# ------------------------------------------------------------------ bad input
def _one_line_error(rc, err, *needles):
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("morphplayer: "), err
    for n in needles:
        assert n in lines[0], lines[0]


@pytest.mark.parametrize("size", ["0x360", "100000x100", "640x0", "640", "axb", "-5x5"])
def test_bad_size(tmp_path, capsys, size):
    rc, err = _run(["render", _fox(), "-o", str(tmp_path / "x"), f"--size={size}"], capsys)
    _one_line_error(rc, err, "--size")
    assert not (tmp_path / "x").exists()


def _scene(tmp_path, js):
    import shutil
    shutil.copy(data_file("gltf/Fox.glb"), tmp_path / "Fox.glb")
    p = tmp_path / "s.scene.json"
    p.write_text(json.dumps(js))
    return p


@pytest.mark.parametrize("js,needle", [
    ({"version": 1, "a": {"motion": "Fox.glb#Walk"}, "colour": 1}, "unknown key 'colour'"),
    ({"version": 1, "a": {"motion": "Fox.glb#Walk", "speed": 2}}, "unknown key 'speed'"),
    ({"version": 1, "a": {"motion": "Missing.glb#Walk"}}, "'Missing.glb' not found"),
    ({"version": 1, "a": {"motion": "Fox.glb#Walk", "mesh": "nope.glb"}}, "'nope.glb' not found"),
    ({"version": 1, "a": {"motion": "Fox.glb#Fly"}}, "no animation named 'Fly'"),
    ({"version": 1, "a": {"motion": "../Fox.glb"}}, "escapes"),
    ({"version": 2, "a": {"motion": "Fox.glb"}}, "version"),
    ({"version": 1}, "missing 'a' (the character the morph starts from)"),
    ({"version": 1, "a": {"motion": "Fox.glb"}, "camera": {"zoom": 2}}, "unknown key 'zoom'"),
    ({"version": 1, "a": {"motion": "Fox.glb"}, "map": "none.map.json"}, "'none.map.json' not found"),
])
def test_bad_scene(tmp_path, capsys, js, needle):
    p = _scene(tmp_path, js)
    rc, err = _run(["render", str(p), "-o", str(tmp_path / "out")], capsys)
    _one_line_error(rc, err, needle)
    assert not (tmp_path / "out").exists()


def test_scene_not_json(tmp_path, capsys):
    p = tmp_path / "bad.scene.json"
    p.write_text('{"version": 1,\n "a": }')
    rc, err = _run(["render", str(p), "-o", str(tmp_path / "out")], capsys)
    _one_line_error(rc, err, "bad.scene.json:2:", "JSON")


def test_missing_scene_file(tmp_path, capsys):
    rc, err = _run(["render", str(tmp_path / "nothing.scene.json"), "-o", str(tmp_path / "o")], capsys)
    _one_line_error(rc, err, "no such file")


def test_unavailable_egl_is_one_line_with_the_fix(tmp_path):
    """A machine without EGL: simulated by pointing at a library that does not exist."""
    env = dict(os.environ, MORPHPLAYER_LIBEGL=str(tmp_path / "libEGL-missing.so"))
    r = subprocess.run([sys.executable, "-m", "morphplayer", "render", _fox(),
                        "-o", str(tmp_path / "o")], capture_output=True, text=True, env=env, cwd=ROOT)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("morphplayer: EGL: "), r.stderr
    assert "libegl1" in lines[0] and "libegl-mesa0" in lines[0]
    assert "Traceback" not in r.stderr and not (tmp_path / "o").exists()


def test_unnamed_animation_of_a_many_animation_glb_is_named_in_a_note(gl_ctx, tmp_path, capsys):
    """`render Fox.glb` plays the first of its three animations; a retargeted
    clip is appended last, so the user is told which one plays and how to
    pick another.  Naming one, or a file with one animation, says nothing."""
    fox = str(data_file("gltf/Fox.glb"))
    rc, err = _run(["render", fox, "-o", str(tmp_path / "a"), "--size", "32x24", "--frames", "1", "-q"], capsys)
    assert rc == 0, err
    assert err.splitlines() == [
        "morphplayer: warning: Fox.glb has 3 animations (Survey, Walk, Run); playing 'Survey'; "
        "pick another as Fox.glb#NAME, e.g. Fox.glb#Run"]
    for spec in (fox + "#Walk", str(data_file("gltf/CesiumMan.glb"))):
        rc, err = _run(["render", spec, "-o", str(tmp_path / "b"), "--size", "32x24", "--frames", "1", "-q"],
                       capsys)
        assert rc == 0 and err == "", err


def test_png_encoder_roundtrip():
    rng = np.random.default_rng(1)
    for shape in ((1, 1, 3), (7, 5, 3), (33, 64, 4), (180, 320, 3)):
        im = rng.integers(0, 256, shape, dtype=np.uint8)
        back = np.asarray(Image.open(io.BytesIO(encode_png(im))))
        assert back.shape == shape and np.array_equal(back, im)


def test_missing_golden_folder_is_bad_input(tmp_path, capsys):
    rc, err = _run(["render", _fox(), "-o", str(tmp_path / "o"), "--golden", str(tmp_path / "nothing")], capsys)
    _one_line_error(rc, err, "golden folder not found")
    assert not (tmp_path / "o").exists()


def test_dual_quaternion_option(gl_ctx, tmp_path, capsys):
    lin, dq = tmp_path / "lin", tmp_path / "dq"
    args = ["render", _fox(), "--size", "96x64", "--frames", "1", "-q", "--no-contact-sheet"]
    assert _run(args + ["-o", str(lin)], capsys)[0] == 0
    assert _run(args + ["-o", str(dq), "--skinning", "dual_quaternion"], capsys)[0] == 0
    a = np.asarray(Image.open(lin / "frame_00000.png")).astype(int)
    b = np.asarray(Image.open(dq / "frame_00000.png")).astype(int)
    # Same figure, slightly different deformation at the joints.
    assert 0 < np.mean(np.any(a != b, axis=2)) < 0.05


def test_default_capture_rate_rounds_a_fitted_glTF_rate():
    from morphplayer.core.motion import nominal_rate   # what render_scene uses by default
    assert nominal_rate(21 / 0.7083333) == 30.0     # Fox's Walk read at about 30 fps
    assert nominal_rate(120.0) == 120.0
    assert nominal_rate(24.17) == 24.0
    assert nominal_rate(12.5) == 12.5 and nominal_rate(0.5) == 0.5
