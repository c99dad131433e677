"""``morphplayer transition --blend``: the inertialized BVH, its report, the one-line error."""
import json

import numpy as np
import pytest

from morphplayer.cli import main
from tests.conftest import data_file
from tests.commands.test_cli_transition import identity_map, run  # noqa: F401 - fixture


def test_inertialize_writes_bvh_and_report(tmp_path, capsys, identity_map):
    from morphplayer.core.fk import fk
    from morphplayer.io.bvh import read_bvh
    walk, other = data_file("bvh/02_01.bvh"), data_file("bvh/07_01.bvh")
    outs = {}
    for blend in ("crossfade", "inertialize"):
        out = tmp_path / f"{blend}.bvh"
        rc, err = run(capsys, "transition", str(walk), str(other), "--map", identity_map, "--at", "120:40",
                      "--length", "0.5", "--blend", blend, "-o", str(out))
        assert rc == 0, err
        outs[blend] = (read_bvh(out), json.loads((tmp_path / f"{blend}.report.json").read_text()))
    (mc, rc_), (mi, ri) = outs["crossfade"], outs["inertialize"]
    assert "blend" not in rc_ and ri["blend"] == "inertialize" and list(ri)[-1] == "blend"
    assert ri["window"] == rc_["window"] and mi.num_frames == mc.num_frames
    s, e = ri["window"]["start"], ri["window"]["end"]
    # A is not sampled after the switch; B from it on
    assert ri["a_time"][s] is not None and all(x is None for x in ri["a_time"][s + 1:])
    assert all(x is not None for x in ri["b_time"][s + 1:])
    w = np.array(ri["weights"])
    assert np.all(w[:s + 1] == 0) and np.all(w[e + 1:] == 1) and np.all(np.diff(w) >= 0)
    # the files agree before the switch and after the window; they differ inside it
    pc = fk(mc.skeleton, mc.local_rot, mc.root_pos, mc.local_pos)[1]
    pi = fk(mi.skeleton, mi.local_rot, mi.root_pos, mi.local_pos)[1]
    size = mc.skeleton.size()
    assert np.abs(pc[:s + 1] - pi[:s + 1]).max() < 1e-5 * size  # (BVH text rounding)
    assert np.abs(pc[e + 1:] - pi[e + 1:]).max() < 1e-5 * size
    assert np.abs(pc[s + 1:e] - pi[s + 1:e]).max() > 1e-2 * size


@pytest.mark.parametrize("value", ["dead", "Inertialize", ""])
def test_bad_blend_is_one_line_exit_2(tmp_path, capsys, identity_map, value):
    out = tmp_path / "x.bvh"
    rc, err = run(capsys, "transition", str(data_file("bvh/02_01.bvh")), str(data_file("bvh/07_01.bvh")),
                  "--map", identity_map, "--blend", value, "-o", str(out))
    assert rc == 2 and err.count("\n") == 1
    assert err.startswith("morphplayer: --blend: must be one of crossfade, inertialize")
    assert not out.exists()
