"""Joint limits through the command line on real files: ``retarget`` limits by
default (derived from the target's own clips, or the map's ``limits``),
``--no-limits`` is the paper's pure transfer, bad limits get one line."""
import json
import math

import numpy as np
import pytest

from morphplayer.cli import main
from morphplayer.core.joint_limits import target_limits
from morphplayer.io.bvh import read_bvh
from morphplayer.io.load import load_motion_and_asset, load_placed
from tests.conftest import data_file
from tests.test_cli_retarget import MAPS


def cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def pure_flags():
    """``--no-limits``, and ``--no-contacts`` where retarget has foot contacts:
    the flags that give the paper's pure transfer."""
    import argparse

    from morphplayer.cli import build_parser
    p = build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    opts = {o for a in sub.choices["retarget"]._actions for o in a.option_strings}
    return ["--no-limits"] + (["--no-contacts"] if "--no-contacts" in opts else [])


def suggested(tmp_path, a, b, name="m.json"):
    p = tmp_path / name
    assert main(["map", "suggest", str(a), str(b), "-o", str(p)]) == 0
    return p


def glb_limits(path):
    """The limits ``retarget`` derives for a glTF target: all its clips, canonical."""
    from morphplayer.core.units import to_canonical
    tgt, asset, place = load_placed(path)
    clips = [to_canonical(m, place).local_rot for m in asset.animations.values()]
    return tgt, target_limits(tgt.skeleton, clips)


# ------------------------------------------------------------------ real targets with their own clips
@pytest.mark.parametrize("target", ["gltf/Fox.glb", "corpus/files/kaykit_rig_medium.glb"])
def test_limited_output_stays_inside_the_targets_own_limits(tmp_path, capsys, target):
    pytest.importorskip("morphplayer.io.gltf")
    src_p, tgt_p = data_file("bvh/02_01.bvh"), data_file(target)
    mp = MAPS / "map_cmu_fox.json" if "Fox" in target else suggested(tmp_path, src_p, tgt_p)
    lim, free = tmp_path / "lim.glb", tmp_path / "free.glb"
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", lim, "--name", "L")
    assert rc == 0, err
    rc, _, err_free = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", free, "--name", "L",
                          *pure_flags())
    assert rc == 0, err_free
    tgt, L = glb_limits(tgt_p)
    fps = read_bvh(src_p).fps  # read at the keys' own rate: no resampling between keys
    got = load_placed(f"{lim}#L", fps=fps)[0]
    raw = load_placed(f"{free}#L", fps=fps)[0]
    idx = L.indices(tgt.skeleton)
    # float32 keys: a tolerance well above their rounding (~1e-7 rad)
    assert L.inside(got.local_rot[:, idx], outer=True, tol=1e-5).all()
    ex = L.excess(raw.local_rot[:, idx])
    assert ex.max() > math.radians(5.0)         # the human's motion does go past the target's range
    # where the pure transfer was inside the range (by more than the keys' rounding), nothing changed
    inside = L.inside(raw.local_rot[:, idx], outer=False, tol=-1e-5)
    # the reader samples between float32 key times: keep frames whose neighbours are inside too
    inside[1:-1] &= inside[:-2] & inside[2:]
    inside[[0, -1]] = False
    assert inside.any()
    assert np.array_equal(got.local_rot[:, idx][inside], raw.local_rot[:, idx][inside])
    # the joints that went past are listed: name, frames, how far
    listed = [ln for ln in err.splitlines() if "deg past its range" in ln]
    assert listed and "limits:" in err and "limits:" not in err_free
    worst = tgt.skeleton.names[idx[int(np.argmax(ex.max(axis=0)))]]
    assert any(worst in ln for ln in listed), (worst, listed)


def test_bvh_target_limits_from_its_clip_and_pure_transfer_flags(tmp_path, capsys):
    """A CMU subject onto another (its own clip gives the limits): the limited
    file stays in range; the pure transfer keeps the bone-direction invariant."""
    from morphplayer.core.correspondence import bind_mapping
    from tests.core.test_retarget import worst_invariant_deg
    src_p, tgt_p = data_file("bvh/02_01.bvh"), data_file("corpus/files/cmu_dazfriendly_03_03.bvh")
    mp = suggested(tmp_path, src_p, tgt_p)
    lim, free = tmp_path / "lim.bvh", tmp_path / "free.bvh"
    assert cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", lim)[0] == 0
    assert cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", free, *pure_flags())[0] == 0
    src = read_bvh(src_p)
    pure = read_bvh(free)
    b = bind_mapping(json_map(mp), src.skeleton, pure.skeleton)
    worst, n = worst_invariant_deg(src, pure, b)
    assert n >= 10 and worst < 0.05, worst      # 6 written decimals of degrees
    # limited: inside the target's own limits (canonical frames, as the command derives them)
    tgt = load_placed(tgt_p)[0]
    L = target_limits(tgt.skeleton, [tgt.local_rot])
    got = load_placed(lim, "cm")[0]
    idx = L.indices(tgt.skeleton)
    assert L.inside(got.local_rot[:, idx], outer=True, tol=1e-5).all()
    worst_l, _ = worst_invariant_deg(src, read_bvh(lim), b)
    assert worst_l > worst                       # the limits did change something


def json_map(p):
    from morphplayer.io.mapfile import read_mapfile
    return read_mapfile(p)


# ------------------------------------------------------------------ limits in the map file
def test_map_limits_hold_a_joint_to_its_cone(tmp_path, capsys):
    src_p, tgt_p = data_file("bvh/02_01.bvh"), data_file("bvh/07_01.bvh")
    from morphplayer.core.correspondence import identity_mapping
    from morphplayer.io.mapfile import format_mapfile
    text = format_mapfile(identity_mapping(read_bvh(src_p).skeleton)).rstrip().rstrip("}")
    text += ',\n  "limits": {\n    "LeftUpLeg": {"swing": 5, "soft": 2}\n  }\n}\n'
    mp = tmp_path / "m.json"
    mp.write_text(text)
    out = tmp_path / "o.bvh"
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", out)
    assert rc == 0, err
    from morphplayer.core.joint_limits import limits_from_spec
    m = read_bvh(out)
    L = limits_from_spec(m.skeleton, {"LeftUpLeg": {"swing": 5.0, "soft": 2.0}})
    assert L.inside(m.local_rot[:, L.indices(m.skeleton)], outer=True, tol=1e-5).all()
    assert any("  LeftUpLeg: " in ln for ln in err.splitlines())


@pytest.mark.parametrize("entry, line, what", [
    ('"limits": [1, 2]', 3, '"limits" must be an object'),
    ('"limits": {\n "LeftLeg": {"swing": 200}}', 4, '"swing" must be'),
    ('"limits": {\n "LeftLeg": {"swing": 30},\n "LeftArm": {"twist": [20, -20]}}', 5, '"twist" must be'),
    ('"limits": {\n "LeftLeg": {"bend": 30}}', 4, "unknown key 'bend'"),
    ('"limits": {\n "LeftLeg": {"soft": 3}}', 4, 'neither "swing" nor "twist"'),
    ('"limits": {\n "LeftLeg": {"swing": 30, "axis": [0, 0, 0]}}', 4, '"axis" must be'),
])
def test_bad_limits_get_one_line_naming_file_and_line(tmp_path, capsys, entry, line, what):
    src_p, tgt_p = data_file("bvh/02_01.bvh"), data_file("bvh/07_01.bvh")
    mp = tmp_path / "m.json"
    mp.write_text('{"pairs": [["Hips", "Hips"]],\n\n' + entry + "\n}\n")
    out = tmp_path / "o.bvh"
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", out)
    assert rc == 2 and err.count("\n") == 1 and not out.exists()
    assert err.startswith(f"morphplayer: {mp}:{line}: ") and what in err, err


def test_limits_naming_a_joint_the_target_lacks(tmp_path, capsys):
    src_p, tgt_p = data_file("bvh/02_01.bvh"), data_file("bvh/07_01.bvh")
    mp = tmp_path / "m.json"
    mp.write_text('{"pairs": [["Hips", "Hips"], ["LeftUpLeg", "LeftUpLeg"]],\n "limits": {\n'
                  '  "LeftLeg": {"swing": 30},\n  "Tail": {"swing": 30}}\n}\n')
    out = tmp_path / "o.bvh"
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", out)
    assert rc == 2 and err.count("\n") == 1 and not out.exists()
    assert err.startswith(f"morphplayer: {mp}:4: ") and "'Tail'" in err, err
