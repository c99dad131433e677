"""``transition -o OUT.glb``: the same morph as OUT.bvh, in metres and Y up."""
import json

import numpy as np
import pytest

from morphplayer.cli import main
from tests.commands.transition_case import walk_run_args
from tests.conftest import data_file

pytestmark = pytest.mark.filterwarnings("ignore")


def test_glb_holds_the_bvh_morph_in_metres(tmp_path, capsys):
    from morphplayer.core.fk import fk
    from morphplayer.io.bvh import read_bvh
    from morphplayer.io.gltf import read_gltf
    args = walk_run_args(tmp_path)
    assert main(args + ["-o", str(tmp_path / "m.bvh")]) == 0
    assert main(args + ["-o", str(tmp_path / "m.glb")]) == 0, capsys.readouterr().err
    rep_bvh = (tmp_path / "m.report.json").read_text()
    assert json.loads(rep_bvh)["window"] == {"start": 120, "end": 180}
    b = read_bvh(tmp_path / "m.bvh")
    a = read_gltf(tmp_path / "m.glb", fps=b.fps)
    g = next(iter(a.animations.values()))
    assert a.skeleton.names == b.skeleton.names and g.num_frames == b.num_frames
    pb = fk(b.skeleton, b.local_rot, b.root_pos, b.local_pos)[1]
    pg = fk(g.skeleton, g.local_rot, g.root_pos, g.local_pos)[1]
    height = float(np.ptp(pb[0, :, 1]))
    # float32 in the GLB, 6 decimals in the BVH: far below a millimetre on a 1.7 m figure
    np.testing.assert_allclose(pg, pb, atol=2e-5 * max(height, 1.0))


def test_other_suffixes_are_refused(tmp_path, capsys):
    walk = data_file("bvh/02_01.bvh")
    rc = main(["transition", str(walk), str(walk), "--map", str(walk), "-o", str(tmp_path / "m.obj")])
    err = capsys.readouterr().err
    assert rc == 2 and "must be a .bvh, .glb or .fbx file, not .obj" in err
