"""The MP4 container: index first (+faststart), BT.709 tags, a note for odd sizes."""
import subprocess
import warnings

import numpy as np
import pytest

from morphplayer.render.encode import mp4_problem
from tests.fuzz.cases import bvh_text


def _boxes(path):
    data = path.read_bytes()
    pos, kinds = 0, []
    while pos < len(data):
        n = int.from_bytes(data[pos:pos + 4], "big")
        kinds.append(data[pos + 4:pos + 8].decode("latin-1"))
        pos += n
    return kinds


@pytest.mark.parametrize("size", ["64x36", "65x37"])
def test_mp4_index_first_bt709_and_odd_size_note(gl_ctx, tmp_path, size):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    from morphplayer.commands.render import parse_size
    from morphplayer.io.bvh import parse_bvh
    from morphplayer.player.clip_session import ClipSession
    from morphplayer.render.capture import render_scene
    from morphplayer.render.scene import place_characters
    from morphplayer.io.clip_scene import Scene, load_scene_character
    src = tmp_path / "w.bvh"
    src.write_text(bvh_text(frames=np.random.default_rng(0).uniform(-20, 20, (8, 9))))
    scene = Scene(src, [load_scene_character("a", str(src), None, src)])
    out = tmp_path / "v.mp4"
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        render_scene(ClipSession(scene, place_characters), out, size=parse_size(size), frames=5, ctx=gl_ctx, progress=False, contact_sheet=False)
    notes = [str(w.message) for w in got if "odd side" in str(w.message)]
    w, h = parse_size(size)
    if w % 2:
        assert notes == [f"{w}x{h} has an odd side; the MP4 is padded to {w + 1}x{h + 1} (H.264 4:2:0 needs even sizes)"]
    else:
        assert notes == []
    kinds = _boxes(out)
    assert kinds.index("moov") < kinds.index("mdat"), kinds     # playable while downloading
    assert mp4_problem(out) is None
    info = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(out)],
                          capture_output=True, text=True).stderr
    assert "yuv420p(tv, bt709, progressive)" in info, info
    assert f"{w + w % 2}x{h + h % 2}" in info


def test_mp4_problem_names_what_is_missing(tmp_path):
    p = tmp_path / "x.mp4"
    p.write_bytes(b"\0\0\0\x10ftypisom\0\0\0\0" + b"\0\0\0\x10mdat" + bytes(8))
    assert mp4_problem(p) == "the file has no moov index (not finished)"
    p.write_bytes(b"\0\0\0\x10ftypisom\0\0\0\0" + b"\0\0\1\0moov")
    assert "runs past the end" in mp4_problem(p)
