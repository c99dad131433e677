"""Joint limits through the command line on real files: ``retarget`` limits by
default (derived from the target's own clips, or the map's ``limits``),
``--no-limits`` is the paper's pure transfer, bad limits get one line."""
import json
import math

import numpy as np
import pytest

from morphplayer.cli import main
from morphplayer.core.joint_limits_derive import target_limits
from morphplayer.io.bvh import read_bvh
from morphplayer.io.load import load_motion_and_asset, load_placed
from tests.conftest import data_file
from tests.commands.test_cli_retarget import MAPS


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
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", lim, "--name", "L",
                     "--limits", "all", "--no-contacts")  # the limits step alone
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
    assert cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", lim, "--no-contacts")[0] == 0
    assert cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", free, *pure_flags())[0] == 0
    src = read_bvh(src_p)
    pure = read_bvh(free)
    b = bind_mapping(json_map(mp), src.skeleton, pure.skeleton)
    worst, n = worst_invariant_deg(src, pure, b)
    assert n >= 10 and worst < 0.05, worst      # 6 written decimals of degrees
    # limited: inside the target's own limits (canonical frames, as the command derives them)
    tgt = load_placed(tgt_p)[0]
    L = target_limits(tgt.skeleton, [tgt.local_rot], scope="hinges")   # the command's default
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
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", out, "--no-contacts")
    assert rc == 0, err
    from morphplayer.core.joint_limits_derive import limits_from_spec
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


# ------------------------------------------------------------------ transition
def transition_flags():
    import argparse

    from morphplayer.cli import build_parser
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    opts = {o for a in sub.choices["transition"]._actions for o in a.option_strings}
    return ["--no-limits"] + (["--no-contacts"] if "--no-contacts" in opts else [])


def test_transition_limits_the_window_only_and_no_limits_is_the_pure_blend(tmp_path, capsys):
    """CMU walk -> Fox walk, inertialized: the decaying offset takes meta
    joints past both figures' ranges.  Limited, the window frames stay inside
    the meta limits; frames outside it are the same bytes as the pure blend's;
    ``--no-limits`` writes what the player's pure blend bakes."""
    pytest.importorskip("morphplayer.io.gltf")
    from morphplayer.core.morph_limits import meta_limits
    from morphplayer.io.bvh import format_bvh
    from morphplayer.core.units import into_file_frame
    from morphplayer.player.export import bake
    from morphplayer.player.scene import session_from_files
    from morphplayer.player.session import TransitionSettings
    a, b = data_file("bvh/02_01.bvh"), data_file("gltf/Fox.glb")
    args = [a, f"{b}#Walk", "--map", MAPS / "map_cmu_fox.json", "--blend", "inertialize", "--at", "74:0",
            "--length", "0.5"]
    lim, free = tmp_path / "lim.bvh", tmp_path / "free.bvh"
    rc, _, err = cli(capsys, "transition", *args, "-o", lim)
    assert rc == 0, err
    rc, _, err_free = cli(capsys, "transition", *args, "-o", free, *transition_flags())
    assert rc == 0, err_free
    assert "limits held" in err and "limits held" not in err_free
    rep = json.loads((tmp_path / "lim.report.json").read_text())
    assert rep == json.loads((tmp_path / "free.report.json").read_text())
    s, e = rep["window"]["start"], rep["window"]["end"]
    got, raw = read_bvh(lim), read_bvh(free)
    assert np.array_equal(got.local_rot[:s], raw.local_rot[:s])
    assert np.array_equal(got.local_rot[e + 1:], raw.local_rot[e + 1:])
    assert not np.array_equal(got.local_rot[s:e + 1], raw.local_rot[s:e + 1])
    # --no-limits: the player's own pure blend, baked
    session = session_from_files(str(a), f"{b}#Walk", str(MAPS / "map_cmu_fox.json"),
                                 transition=TransitionSettings((74, 0), 0.5, blend="inertialize"), loops=(False, False))
    session.set_limits(False)
    want = format_bvh(into_file_frame(bake(session).motion, session.a.placement))
    assert free.read_text() == want
    # limited: inside the meta limits (A is Y up: its file's rotations are the session's), 6 decimals
    L = meta_limits(session.rig)
    idx = L.indices(got.skeleton)
    assert (idx >= 0).all()
    assert L.inside(got.local_rot[s:e + 1][:, idx], outer=True, tol=1e-5).all()
    assert not L.inside(raw.local_rot[s:e + 1][:, idx], outer=False, tol=-1e-5).all()  # past the range
    # the pure blend before the window is A itself: every bone of A points where A's does
    from morphplayer.core.fk import motion_fk
    meta = session.meta
    A = read_bvh(a)
    _, pm = motion_fk(raw)
    _, pa = motion_fk(A)
    worst, n = 0.0, 0
    for m_ in range(1, meta.skeleton.num_joints):
        p_ = int(meta.skeleton.parents[m_])
        ja, jp = int(meta.joint[0, m_]), int(meta.joint[0, p_])
        if ja < 0 or jp < 0 or int(A.skeleton.parents[ja]) != jp or np.linalg.norm(A.skeleton.offsets[ja]) < 1e-9:
            continue
        dm, da = pm[:s, m_] - pm[:s, p_], pa[:s, ja] - pa[:s, jp]
        cos = np.sum(dm * da, -1) / np.linalg.norm(dm, axis=-1) / np.linalg.norm(da, axis=-1)
        worst = max(worst, float(np.degrees(np.arccos(np.clip(cos, -1, 1))).max()))
        n += 1
    assert n >= 15 and worst < 0.05, (n, worst)   # 6 written decimals
