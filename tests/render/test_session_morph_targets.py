"""The player plays morph-target weights: a session's frame carries the
weights of each side's clip at the clip time it samples."""
from __future__ import annotations

import numpy as np

from morphplayer.player.scene import session_from_files
from morphplayer.render.session_frames import session_frame

from tests.conftest import ROOT, data_file
from tests.io.morph_files import morph_copy


def test_session_frames_carry_clip_weights(tmp_path):
    b = tmp_path / "cesium_morph.glb"
    morph_copy(data_file("gltf/CesiumMan.glb"), b, T=3)
    s = session_from_files(f"{data_file('gltf/Fox.glb')}#Walk", str(b),
                           ROOT / "tests" / "data" / "map_fox_cesiumman.json")
    assert s.b.mesh.morph is not None and s.a.mesh.morph is None
    t0, t1 = s.window
    seen = []
    for t in (0.5 * (t0 + t1), t1 + 0.4, t1 + 0.9):
        fr = session_frame(s, t)
        draws = {d.handle: d for d in fr.characters}
        f = s.evaluate(t)
        assert draws["a"].morph_weights is None if "a" in draws else True
        mw = draws["b"].morph_weights
        m = s.b.motion if s.b.motion.morph_weights is not None else s.b.base_motion
        np.testing.assert_allclose(mw, m.sample_morph(f.b_time), atol=1e-12)
        seen.append(mw)
    assert np.abs(seen[1] - seen[2]).max() > 0.01   # the weights are animated, not constant
