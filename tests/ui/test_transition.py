"""The transition panel: picking a cell of the pose-distance heat map sets (i, j)."""
import math

import numpy as np
import pytest

from morphplayer.ui import transition_query
from morphplayer.ui.testing import center

pytestmark = pytest.mark.usefixtures("demo_scene")
SIZE = (1280, 720)


def test_clicking_a_heat_map_cell_picks_the_frames(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["transition"]
    assert s.settings.at == "auto"
    x0, y0, w, h = panel.plot_rect
    fa, fb = panel.matrix_shape
    ka, kb = panel.cell
    u, v = 0.3, 0.4                                      # fractions of the plot, from its top-left
    d.move(x0 + u * w, y0 + v * h)
    d.click(x0 + u * w, y0 + v * h)
    # The plot's x axis is A's frames (0..fa), its y axis B's (0..fb), upwards.
    i = round(math.floor(u * fa / ka) * ka)
    j = round(math.floor((1 - v) * fb / kb) * kb)
    assert s.settings.at != "auto", ui.app.last_error
    ai, bj = s.settings.at
    assert abs(ai - i) <= ka and abs(bj - j) <= kb
    assert s.plan.a_start == pytest.approx(ai / s.a.motion.fps)
    assert transition_query.transition_settings(s)["auto"] is False
    # The timeline's window moved there too.
    assert transition_query.transition_window(s)[0] == pytest.approx(s.plan.start)
    # "auto" goes back to the best candidate.
    d.click(*center(panel.rects["auto"]))
    assert s.settings.at == "auto"
    best = s.matches.best
    assert s.plan.a_start == pytest.approx(best.a_time)


def test_a_candidate_row_picks_it(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["transition"]
    cands = transition_query.candidates(s)
    assert len(cands) >= 2
    d.click(*center(panel.rects["candidate:1"]))
    i, j, _ = cands[1]
    assert s.settings.at == (round(i), round(j))


def test_length_curve_and_time_warp(make_ui):
    ui, d = make_ui(SIZE)
    s = ui.app.session
    assert ui.app.set_transition(length=1.0, curve="cosine", time_warp=True)
    assert s.settings.length == 1.0 and s.settings.curve == "cosine" and s.settings.time_warp
    w0, w1 = s.window
    assert w1 - w0 == pytest.approx(1.0)
    d.frames(2)
    # A bad value is refused, shown, and nothing changes.
    assert not ui.app.set_transition(length=-2.0)
    assert s.settings.length == 1.0 and "length" in ui.app.last_error
    d.frames(2)


def test_the_timeline_shows_the_window(make_ui):
    ui, d = make_ui((640, 360))
    s = ui.app.session
    w0, w1 = s.window
    x, y, w, h = ui.app.panels["playback"].timeline_rect
    img = ui.image()
    row = img[int(y + h * 0.7), int(x):int(x + w)].astype(int)
    inside = row[int((w0 + 0.1 * (w1 - w0)) / s.duration * w)]
    outside = row[int(0.5 * w0 / s.duration * w)]
    assert inside[0] - inside[2] > 20 and abs(outside[0] - outside[2]) < 10   # the orange band, only there


def test_the_heat_map_shows_the_matrix_the_right_way_up(make_ui):
    """Both axes: where the session's distance is low the picture is dark (viridis)."""
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["transition"]
    x0, y0, w, h = panel.plot_rect
    D, _ = transition_query.distance_matrix(s)
    na, nb = D.shape
    img = ui.image().astype(float)
    rng = np.random.default_rng(0)
    vals, pix, pix_flipped = [], [], []
    for u, v in rng.uniform(0.05, 0.95, (300, 2)):
        ci, cj = int(u * na), int((1 - v) * nb)        # x: A's frames; y: B's, upwards
        if np.isfinite(D[ci, cj]):
            vals.append(D[ci, cj])
            pix.append(img[int(y0 + v * h), int(x0 + u * w)].sum())
            pix_flipped.append(img[int(y0 + (1 - v) * h), int(x0 + u * w)].sum())
    assert np.corrcoef(vals, pix)[0, 1] > 0.9
    assert np.corrcoef(vals, pix_flipped)[0, 1] < 0.5


@pytest.fixture
def clamped_scene(tmp_path):
    """A walk (02_01, 2.9 s) into a run (09_01, 1.2 s), both clamped, 1 s window."""
    import json
    from morphplayer.core.correspondence import identity_mapping
    from morphplayer.io.bvh import read_bvh
    from morphplayer.io.mapfile import write_mapfile
    from tests.conftest import data_file
    for name in ("02_01", "09_01"):   # a scene names files inside its folder
        (tmp_path / f"{name}.bvh").write_bytes(data_file(f"bvh/{name}.bvh").read_bytes())
    write_mapfile(tmp_path / "id.map.json", identity_mapping(read_bvh(tmp_path / "02_01.bvh").skeleton))
    scene = tmp_path / "clamped.scene.json"
    scene.write_text(json.dumps({"version": 1, "a": {"motion": "02_01.bvh", "loop": False},
                                 "b": {"motion": "09_01.bvh", "loop": False}, "map": "id.map.json",
                                 "transition": {"at": "auto", "length": 1.0}}))
    return scene


def test_a_pick_past_a_clips_end_is_clamped_and_said(make_ui, clamped_scene):
    """Frames whose window would run past B's end move to B's last start that
    fits, and the panel says why; the session's window then ends inside B."""
    ui, d = make_ui(SIZE, scene=clamped_scene)
    s, panel = ui.app.session, ui.app.panels["transition"]
    mb = s.b.motion
    last = int(np.floor((mb.duration - 1.0) * mb.fps + 1e-6))       # B's latest start frame that fits
    assert panel.pick(20, mb.num_frames - 5)                         # moved
    assert s.settings.at == (20, last)
    assert s.plan.b_end <= mb.duration + 1e-9 < (last + 1) / mb.fps + 1.0
    err = ui.app.last_error
    assert f"B frame {mb.num_frames - 5}" in err and "past B's end" in err and f"B frame {last} instead" in err
    # a start that fits is taken as it is
    assert not panel.pick(20, last) and s.settings.at == (20, last)
    # every cell of the heat map, and every candidate row, opens a window that fits
    for i, j, _ in transition_query.candidates(s):
        assert not panel.pick(round(i), round(j)), (i, j)
        assert s.plan.a_end <= s.a.motion.duration + 1e-9 and s.plan.b_end <= mb.duration + 1e-9
    d.frames(2)
