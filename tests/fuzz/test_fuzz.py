"""Property tests over generated and damaged inputs (strategies.py).

The promise for every reader: a result, or an :class:`InputError` (one line,
naming the file); never another exception, a hang or a warning turned
traceback.  Where a BVH loads, writing and reading it back gives the same
skeleton and frames.  The CI profile runs a few dozen examples per format;
``MORPHPLAYER_FUZZ=long`` thousands (conftest.py).
"""
import warnings

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given  # noqa: E402

from morphplayer.errors import InputError  # noqa: E402
from tests.fuzz import strategies as S  # noqa: E402
from tests.fuzz.cases import bvh_text, check_promise, time_limit  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore")


def _write(folder, item):
    name, data = item
    p = folder / name
    p.write_bytes(data)
    return p


def _loads_or_input_error(fn, *a):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with time_limit(60):
            try:
                return fn(*a)
            except InputError as e:
                s = str(e)
                assert "\n" not in s and s, repr(s)
                return None


@given(S.bvh_files())
def test_bvh_reader_keeps_the_promise_and_round_trips(tmp_path, item):
    from morphplayer.io.bvh import read_bvh, write_bvh
    p = _write(tmp_path, item)
    m = _loads_or_input_error(read_bvh, p)
    if m is None:
        return
    out = tmp_path / "again.bvh"
    write_bvh(out, m)
    m2 = read_bvh(out)
    assert m2.skeleton.names == m.skeleton.names and m2.num_frames == m.num_frames
    from morphplayer.core.fk import fk
    a, b = fk(m.skeleton, m.local_rot, m.root_pos, m.local_pos)[1], fk(m2.skeleton, m2.local_rot, m2.root_pos,
                                                                       m2.local_pos)[1]
    scale = max(1.0, float(np.abs(a).max()))
    np.testing.assert_allclose(b, a, atol=1e-4 * scale)   # 6 decimals written


@given(S.gltf_files())
def test_gltf_reader_keeps_the_promise(tmp_path, item):
    from morphplayer.io.gltf import read_gltf
    _loads_or_input_error(read_gltf, _write(tmp_path, item))


@given(S.map_files())
def test_map_reader_and_binding_keep_the_promise(tmp_path, item):
    from morphplayer.core.correspondence import bind_mapping
    from morphplayer.io.bvh import parse_bvh
    from morphplayer.io.mapfile import read_mapfile
    m = _loads_or_input_error(read_mapfile, _write(tmp_path, item))
    if m is not None:
        sk = parse_bvh(bvh_text().encode()).skeleton
        _loads_or_input_error(bind_mapping, m, sk, sk)


@given(S.scene_files())
def test_scene_reader_keeps_the_promise(tmp_path, item):
    from morphplayer.io.scene import read_scene
    (tmp_path / "ok.bvh").write_text(bvh_text())
    (tmp_path / "m.json").write_text('{"pairs": [["Hips", "Hips"], ["J1", "J1"]]}')
    _loads_or_input_error(read_scene, _write(tmp_path, item))


@given(hypothesis.strategies.one_of(S.bvh_files(), S.gltf_files()))
def test_info_command_keeps_the_promise(tmp_path, item):
    check_promise(["info", _write(tmp_path, item)], seconds=60)
