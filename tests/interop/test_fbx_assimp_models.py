"""FBX files we did not write: assimp's test models with a skinned mesh, a
skeleton and an animation (Debian ``assimp-testmodels``, BSD-3-Clause;
see tests/interop/fbx_tools.py), read by Blender (our reader) and by assimp
(a second, independent one), agree on every joint over the clip.

Both files hold a light, which Blender 5.0's FBX importer cannot read
(morphplayer/io/fbx.py works around it): reading them at all is that
regression test.  Both declare centimetres (``UnitScaleFactor`` 1): Blender
gives metres, assimp the file's centimetres.  Measured agreement: 1.6e-7 of
the height (huesitos), 7.7e-5 (animation_with_skeleton, constant over the
clip: one bone's rest length); the tolerance is 5e-4, a unit error is a
factor of 100 and a clip one frame off about 1e-2.
"""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.core.fk import fk
from morphplayer.io.load import load_motion_and_asset
from tests.interop.fbx_tools import assimp_glb, assimp_models, fbx_double, needs_blender

pytestmark = pytest.mark.filterwarnings("ignore")
MODELS = {"huesitos.fbx": (11, "Action", 48), "animation_with_skeleton.fbx": (17, "ArmatureAction", 26)}


@needs_blender
@pytest.mark.parametrize("name", sorted(MODELS))
def test_blender_and_assimp_read_the_same_clip(name, tmp_path, monkeypatch):
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path / "cache"))
    src = assimp_models() / name
    joints, take, frames = MODELS[name]
    assert fbx_double(src.read_bytes(), b"UnitScaleFactor") == 1.0   # centimetres
    m, asset = load_motion_and_asset(src)
    # Its skeleton, its take under the take's own name, a skinned mesh.
    assert m.skeleton.num_joints == joints and list(asset.animations) == [take] and m.num_frames == frames
    assert asset.mesh is not None and asset.mesh.num_vertices > 0
    h = m.skeleton.height()
    p = fk(m.skeleton, m.local_rot, m.root_pos, m.local_pos)[1]
    assert np.ptp(p, axis=0).max() > 0.05 * h            # the clip moves
    ma = load_motion_and_asset(assimp_glb(src, tmp_path / "a.glb"))[0]
    assert abs(ma.duration - m.duration) <= 1e-6
    common = [n for n in m.skeleton.names if n in ma.skeleton.index]
    assert len(common) >= joints - 2     # Blender adds an "_end" bone per leaf, assimp does not
    i, ia = [m.skeleton.index[n] for n in common], [ma.skeleton.index[n] for n in common]
    for t in np.linspace(0.0, m.duration, 9):
        q = fk(m.skeleton, *m.sample(np.array(t)))[1][i]
        qa = fk(ma.skeleton, *ma.sample(np.array(t)))[1][ia] * 0.01   # cm -> m
        assert np.abs(q - qa).max() <= 5e-4 * h, t
