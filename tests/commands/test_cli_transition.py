"""``morphplayer transition``: the BVH and report it writes, and its one-line errors."""
import json
from pathlib import Path

import numpy as np
import pytest

from morphplayer.cli import main
from morphplayer.io.mapfile import write_mapfile
from tests.conftest import data_file

ROOT = Path(__file__).resolve().parents[2]
CMU_FOX = str(ROOT / "tests" / "data" / "map_cmu_fox.json")


def run(capsys, *argv):
    # These tests check the morph as blended (what the player shows); contacts: tests/core/test_morph_contacts.py.
    if argv and argv[0] == "transition":
        argv = argv + ("--no-contacts",)
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, err


@pytest.fixture(scope="module")
def identity_map(tmp_path_factory):
    from morphplayer.core.correspondence import identity_mapping
    from morphplayer.io.bvh import read_bvh
    sk = read_bvh(data_file("bvh/02_01.bvh")).skeleton
    p = tmp_path_factory.mktemp("maps") / "identity.json"
    write_mapfile(p, identity_mapping(sk))
    return str(p)


def test_walk_to_run_bvh_and_report(tmp_path, capsys, identity_map):
    from morphplayer.io.bvh import read_bvh
    walk, run_ = data_file("bvh/02_01.bvh"), data_file("bvh/02_03.bvh")
    out = tmp_path / "morph.bvh"
    rc, err = run(capsys, "transition", str(walk), str(run_), "--map", identity_map, "--at", "120:40",
                  "--length", "0.5", "--curve", "cosine", "-o", str(out))
    assert rc == 0, err
    rep = json.loads((tmp_path / "morph.report.json").read_text())
    assert list(rep) == ["joints", "window", "frame_time", "a_time", "b_time", "weights"]
    m = read_bvh(out)
    ma, mb = read_bvh(walk), read_bvh(run_)
    n = m.num_frames
    assert m.fps == pytest.approx(ma.fps) and rep["frame_time"] == pytest.approx(1 / ma.fps)
    assert len(rep["weights"]) == len(rep["a_time"]) == len(rep["b_time"]) == n
    assert [j["name"] for j in rep["joints"]] == list(m.skeleton.names)
    assert all(j["a"] == j["b"] == j["name"] for j in rep["joints"])
    w = np.array(rep["weights"])
    s, e = rep["window"]["start"], rep["window"]["end"]
    assert s == 120 and e == 180  # 0.5 s at 120 fps from A's frame 120
    assert np.all(w[:s] == 0) and np.all(w[e + 1:] == 1) and np.all(np.diff(w) >= 0)
    assert w[s] == 0 and w[e] == pytest.approx(1)
    # times: A's own clock before, B's from its frame 40 after; null where unused
    assert rep["a_time"][60] == pytest.approx(60 / ma.fps) and rep["b_time"][60] is None
    assert rep["b_time"][s] is None and rep["b_time"][s + 1] == pytest.approx(40 / mb.fps + 1 / ma.fps)
    assert rep["a_time"][e - 1] is not None and rep["a_time"][e + 5] is None
    assert rep["b_time"][e + 12] == pytest.approx(40 / mb.fps + (e + 12 - s) / ma.fps)
    # frames: A's up to the window, then B's to its end
    assert n == 181 + (mb.num_frames - 1 - 100)
    # before the window the file *is* A (same skeleton: same local rotations)
    from morphplayer.core.quat import qangle
    assert np.max(qangle(m.local_rot[10:110], ma.local_rot[10:110])) < 1e-4
    # walk and run of one subject share bone lengths: 3 channels except the root
    assert len(m.skeleton.channels[0]) == 6 and all(len(c) == 3 for c in m.skeleton.channels[1:])


def test_different_skeletons_get_six_channels_where_bones_change(tmp_path, capsys):
    from morphplayer.io.bvh import read_bvh
    out = tmp_path / "fox.bvh"
    rc, err = run(capsys, "transition", str(data_file("bvh/02_01.bvh")), str(data_file("gltf/Fox.glb")) + "#Walk",
                  "--map", CMU_FOX, "--length", "0.5", "-o", str(out))
    assert rc == 0, err
    assert "auto" in err  # the summary says how the frames were picked
    m = read_bvh(out)
    rep = json.loads(out.with_name("fox.report.json").read_text())
    six = {n for n, c in zip(m.skeleton.names, m.skeleton.channels) if len(c) == 6}
    names = {j["name"]: j for j in rep["joints"]}
    assert {"b_Tail01_012", "b_Tail03_014", "LeftHandIndex1"} <= six  # grows in / shrinks away
    assert "LeftFingerBase" not in six  # CMU's sits on the hand: a zero bone stays zero
    assert names["b_Tail01_012"]["a"] is None and names["LThumb"]["b"] is None
    assert names["Hips/b_Hip_01"] == {"name": "Hips/b_Hip_01", "a": "Hips", "b": "b_Hip_01"}


def test_auto_is_never_worse_than_first_frames(capsys, identity_map):
    from morphplayer.core.meta_skeleton import bind_for_morph, build_meta_skeleton, morph_alignment
    from morphplayer.core.motion_match import find_matches
    from morphplayer.io.bvh import read_bvh
    from morphplayer.io.mapfile import read_mapfile
    a, b = read_bvh(data_file("bvh/02_01.bvh")), read_bvh(data_file("bvh/07_01.bvh"))
    bound, side = bind_for_morph(read_mapfile(identity_map), a.skeleton, b.skeleton)
    res = find_matches(build_meta_skeleton(morph_alignment(bound), side), a, b, 1.5)
    assert res.best.cost <= res.first_frames_cost
    assert res.cost_at(0.0, 0.0) == pytest.approx(res.first_frames_cost)
    # Better by a real margin on two walks (measured: 0.10 vs 1.15), not at (0, 0),
    # and the command opens its window exactly there.
    assert res.best.cost < 0.5 * res.first_frames_cost
    assert (res.best.a_time, res.best.b_time) != (0.0, 0.0)
    out = Path(str(identity_map)).parent / "auto.bvh"
    rc, err = run(capsys, "transition", str(data_file("bvh/02_01.bvh")), str(data_file("bvh/07_01.bvh")),
                  "--map", str(identity_map), "--length", "1.5", "-o", str(out))
    assert rc == 0, err
    rep = json.loads(out.with_name("auto.report.json").read_text())
    k = rep["window"]["start"]
    assert rep["a_time"][k] == pytest.approx(res.best.a_time, abs=1.5 / a.fps)
    # B is not shown at w = 0 (null); its first sampled time, stepped back to
    # the window start, is the matched frame.
    j = next(i for i in range(k, len(rep["b_time"])) if rep["b_time"][i] is not None)
    assert rep["b_time"][j] - (j - k) * rep["frame_time"] == pytest.approx(res.best.b_time, abs=1.5 / a.fps)


@pytest.mark.parametrize("args, msg", [
    (["--length", "9"], "02_01.bvh: the window (9 s) is longer than A"),
    (["--length", "1.5"], "02_03.bvh: the window (1.5 s) is longer than B (1.44166 s"),
    (["--at", "400:3"], "02_01.bvh: --at frame 400 is not a frame of A (0..343)"),
    (["--at", "3:-1"], "02_03.bvh: --at frame -1 is not a frame of B"),
    (["--at", "330:3", "--length", "0.5"], "02_01.bvh: the window from A's frame 330"),
    (["--at", "soon"], "--at: must be 'auto' or FA:FB"),
    (["--length", "0"], "--length: must be a positive number"),
])
def test_bad_arguments(tmp_path, capsys, identity_map, args, msg):
    out = tmp_path / "x.bvh"
    rc, err = run(capsys, "transition", str(data_file("bvh/02_01.bvh")), str(data_file("bvh/02_03.bvh")),
                  "--map", identity_map, "-o", str(out), "--length", "0.5", *args)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("morphplayer: ") and msg in lines[0], err
    assert list(tmp_path.iterdir()) == []


def test_ambiguous_map_is_one_line_and_writes_nothing(tmp_path, capsys):
    # CMU's Spine1 is Neck's ancestor, but on the fox b_Neck_04 and b_Head_05 are made
    # siblings by pairing Neck1 with a joint off the neck chain: ambiguous
    mp = json.loads(Path(CMU_FOX).read_text())
    mp["pairs"] = [p for p in mp["pairs"] if p[0] not in ("Neck1",)] + [["Neck1", "b_RightUpperArm_06"]]
    mp["pairs"] = [p for p in mp["pairs"] if p[0] not in ("RightArm", "RightForeArm", "RightHand")]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(mp, indent=1))
    out = tmp_path / "o" / "x.bvh"
    rc, err = run(capsys, "transition", str(data_file("bvh/02_01.bvh")), str(data_file("gltf/Fox.glb")) + "#Walk",
                  "--map", str(bad), "--length", "0.5", "-o", str(out))
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "ambiguous" in lines[0] and "bad.json" in lines[0], err
    assert "['Head', 'b_Head_05']" in lines[0]
    assert not out.parent.exists() or list(out.parent.iterdir()) == []


def test_output_must_be_bvh(tmp_path, capsys, identity_map):
    rc, err = run(capsys, "transition", str(data_file("bvh/02_01.bvh")), str(data_file("bvh/02_03.bvh")),
                  "--map", identity_map, "-o", str(tmp_path / "x.obj"))
    assert rc == 2 and "must be a .bvh" in err and list(tmp_path.iterdir()) == []


def test_time_warp_locks_the_gait_cycles(tmp_path, capsys, identity_map):
    out = tmp_path / "warp.bvh"
    rc, err = run(capsys, "transition", str(data_file("bvh/02_01.bvh")), str(data_file("bvh/02_03.bvh")),
                  "--map", identity_map, "--at", "100:20", "--length", "0.8", "--time-warp", "-o", str(out))
    assert rc == 0, err
    rep = json.loads(out.with_name("warp.report.json").read_text())
    s, e = rep["window"]["start"], rep["window"]["end"]
    dt = rep["frame_time"]
    a = np.array([x for x in rep["a_time"][s:e]], float)
    b = np.array([x for x in rep["b_time"][s + 1:e + 1]], float)
    ra, rb = np.diff(a) / dt, np.diff(b) / dt
    # A starts at its own rate, B ends at its own; in between B (the faster gait) runs slower
    assert ra[0] == pytest.approx(1.0, abs=0.02) and rb[-1] == pytest.approx(1.0, abs=0.02)
    assert rb[0] < 0.9 and ra[-1] > 1.1
    assert np.all(np.diff(np.array(rep["weights"])) >= 0)


def test_time_warp_without_a_gait_cycle_is_a_warning_and_plain_blend(tmp_path, capsys):
    """Fox's 0.7 s Walk holds no full cycle the estimator trusts: the CLI warns
    once and writes the same file as without --time-warp."""
    fox = f"{data_file('gltf/Fox.glb')}#Walk"
    fox_cmu = str(ROOT / "tests" / "data" / "map_fox_cmu.json")
    args = [fox, str(data_file("bvh/02_01.bvh")), "--map", fox_cmu, "--length", "0.5"]
    rc, err = run(capsys, "transition", *args, "--time-warp", "-o", str(tmp_path / "w.bvh"))
    assert rc == 0, err
    assert err.splitlines()[0] == "morphplayer: warning: no gait cycle found in A; --time-warp ignored"
    rc, err = run(capsys, "transition", *args, "-o", str(tmp_path / "p.bvh"))
    assert rc == 0 and "warning" not in err, err
    assert (tmp_path / "w.bvh").read_bytes() == (tmp_path / "p.bvh").read_bytes()
    assert (tmp_path / "w.report.json").read_bytes() == (tmp_path / "p.report.json").read_bytes()


@pytest.mark.parametrize("a, b, extra", [
    ("02_01", "09_01", ["--length", "0.77"]),                  # B's window ended 3.3 ms past B's end
    ("09_01", "cmu_12_01_walk", ["--length", "0.3"]),          # A's, by rounding the window to frames
    ("09_01", "02_01", ["--length", "1.01", "--time-warp"]),   # the warp stretched a candidate's window
])
def test_auto_picks_a_window_that_fits(tmp_path, capsys, identity_map, a, b, extra):
    """`--at auto` cases that used to be refused ("runs past its end") now write
    the morph, and every clip time the report samples lies inside its clip."""
    from morphplayer.io.bvh import read_bvh
    pa, pb = data_file(f"bvh/{a}.bvh"), data_file(f"bvh/{b}.bvh")
    out = tmp_path / "m.bvh"
    rc, err = run(capsys, "transition", str(pa), str(pb), "--map", identity_map, *extra, "-o", str(out))
    assert rc == 0, err
    rep = json.loads(out.with_name("m.report.json").read_text())
    for key, p in (("a_time", pa), ("b_time", pb)):
        t = [x for x in rep[key] if x is not None]
        assert 0.0 <= min(t) and max(t) <= read_bvh(p).duration + 1e-6


def test_time_warp_stretching_the_window_past_a_clip_is_one_line(tmp_path, capsys, identity_map):
    """The walk 02_01 cut to 1.65 s into the run 02_03 with a 1.4 s window:
    warped, the window covers 1.68 s of the walk, so no start fits."""
    from morphplayer.io.bvh import format_bvh, read_bvh
    walk = tmp_path / "walk.bvh"
    walk.write_text(format_bvh(read_bvh(data_file("bvh/02_01.bvh")).slice(1, 200)))
    out = tmp_path / "m.bvh"
    rc, err = run(capsys, "transition", str(walk), str(data_file("bvh/02_03.bvh")), "--map", identity_map,
                  "--length", "1.4", "--time-warp", "-o", str(out))
    assert rc == 2 and err.startswith(f"morphplayer: {walk}: the window (1.4 s, ") and "with time warp" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


def test_default_window_fits_a_short_game_clip(tmp_path, capsys):
    """A 1.25 s walk cycle is shorter than the 1.5 s default window: the
    default shrinks to three quarters of the shorter clip (said on stderr),
    while an explicit --length that does not fit is still refused."""
    man = data_file("bvh/02_01.bvh")
    knight = data_file("corpus/files/quaternius_knight.glb")
    walk = f"{knight}#HumanArmature|Walking"
    mp = tmp_path / "m.json"
    assert main(["map", "suggest", str(man), walk, "-o", str(mp), "--for-morph"]) == 0
    out = tmp_path / "k.bvh"
    capsys.readouterr()
    assert main(["transition", str(man), walk, "--map", str(mp), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "a window of 0.938 s" in err and out.exists()
    rep = json.loads(out.with_name("k.report.json").read_text())
    w = rep["window"]
    assert (w["end"] - w["start"]) * rep["frame_time"] == pytest.approx(0.9375, abs=rep["frame_time"])
    assert main(["transition", str(man), walk, "--map", str(mp), "-o", str(tmp_path / "x.bvh"),
                 "--length", "1.5"]) == 2
    assert "longer than B" in capsys.readouterr().err and not (tmp_path / "x.bvh").exists()


def test_ik_rooted_feet_paired_with_feet_in_a_chain_morph_unpaired(tmp_path, capsys):
    """A CMU walk into Quaternius' knight through a map that pairs CMU's feet (in
    the leg chain) with the knight's IK-rooted feet (hanging from the floor bone):
    retarget uses such pairs, the meta-skeleton cannot nest them, so the morph
    leaves them unpaired with one warning and writes the BVH (it used to refuse
    every suggested map onto a Quaternius rig)."""
    import warnings
    from tests.core.test_retarget import cmu_knight_pairs
    mp = tmp_path / "cmu_knight.json"
    mp.write_text(json.dumps({"pairs": cmu_knight_pairs()}))
    out = tmp_path / "m.bvh"
    knight = str(data_file("corpus/files/quaternius_knight.glb")) + "#HumanArmature|Walking"
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        rc, err = run(capsys, "transition", str(data_file("bvh/02_01.bvh")), knight, "--map", str(mp),
                      "--length", "0.5", "-o", str(out))
    assert rc == 0, err
    warn = [ln for ln in err.splitlines() if "warning" in ln and "IK effector" in ln]
    assert len(warn) == 1 and "2 pairs" in warn[0] and "LeftFoot -> Foot.L" in warn[0], err
    joints = {j["name"]: j for j in json.loads((tmp_path / "m.report.json").read_text())["joints"]}
    # each figure keeps its own foot: CMU's on A's side only, the knight's on B's
    assert joints["LeftFoot"]["b"] is None and joints["Foot.L"]["a"] is None
    assert any(j["a"] == "LeftLeg" and j["b"] == "LowerLeg.L" for j in joints.values())


def test_two_game_rigs_with_unpaired_roots_and_paired_hooves_morph(tmp_path, capsys):
    """Quaternius' horse into its stag: both rigs hang the body and the IK
    controls (holding the hooves) from an armature root on the floor, which the
    map leaves unpaired while it pairs hoof with hoof.  The morph pairs the two
    roots so both trees nest under one top, keeps the hoof pairs (effectors on
    both sides), and writes the BVH (it was refused as ambiguous)."""
    legs = ["FrontShoulder", "FrontUpperLeg", "FrontLowerLeg", "BackShoulder", "BackLeg", "BackUpperLeg",
            "BackLowerLeg", "FFB", "FF"]
    pairs = [[n, n] for n in ("Back", "Torso", "Torso2", "Torso3", "Neck1", "Neck2", "Neck3", "Head",
                              "Tail1", "Tail2")]
    pairs += [[f"{n}.{s}", f"{n}.{s}"] for s in "LR" for n in legs]
    mp = tmp_path / "horse_stag.json"
    mp.write_text(json.dumps({"pairs": pairs}))
    out = tmp_path / "m.bvh"
    horse = str(data_file("corpus/files/quaternius_horse.glb")) + "#AnimalArmature|Walk"
    stag = str(data_file("corpus/files/quaternius_stag.glb")) + "#AnimalArmature|Walk"
    rc, err = run(capsys, "transition", horse, stag, "--map", str(mp), "--length", "0.5", "-o", str(out))
    assert rc == 0, err
    assert "IK effector" not in err  # hoof with hoof: nothing left unpaired
    joints = json.loads((tmp_path / "m.report.json").read_text())["joints"]
    pair = {(j["a"], j["b"]) for j in joints}
    assert ("AnimalArmature", "AnimalArmature") in pair and ("FFB.L", "FFB.L") in pair
    assert joints[0]["a"] == joints[0]["b"] == "AnimalArmature"


def _cmu_mech_pairs():
    """CMU -> Quaternius' mech, as `map suggest` pairs them; the mech's
    shoulders hang from its Neck, CMU's from Spine1 (the neck's parent)."""
    pairs = [["Hips", "Body"], ["Spine", "Torso"], ["Spine1", "Chest"], ["Neck", "Neck"], ["Head", "Head"]]
    for s, t in (("Left", "L"), ("Right", "R")):
        pairs += [[f"{s}UpLeg", f"UpperLeg.{t}"], [f"{s}Leg", f"LowerLeg.{t}"], [f"{s}Foot", f"Foot.{t}"],
                  [f"{s}Shoulder", f"Shoulder.{t}"], [f"{s}Arm", f"UpperArm.{t}"], [f"{s}ForeArm", f"LowerArm.{t}"]]
    return pairs


@pytest.mark.parametrize("suggested", [True, False])
def test_a_suggested_map_is_fitted_to_the_meta_skeleton_a_hand_written_one_refused(tmp_path, capsys, suggested):
    """The mech's shoulders hang from its neck, CMU's beside it: no one tree
    holds Neck -> Neck and the shoulder pairs.  A suggested map (it carries
    confidences) is fitted: the deeper anchor pair (Neck), then the pair with
    fewer pairs below it (Head), are left out with one warning, and the arms
    stay paired.  The same pairs hand-written are refused as before."""
    import warnings
    pairs = _cmu_mech_pairs()
    doc = {"pairs": pairs, **({"confidence": [0.9] * len(pairs)} if suggested else {})}
    mp = tmp_path / "cmu_mech.json"
    mp.write_text(json.dumps(doc))
    out = tmp_path / "m.bvh"
    mech = str(data_file("corpus/files/quaternius_mech_stan.glb")) + "#Walk"
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        rc, err = run(capsys, "transition", str(data_file("bvh/cmu_12_01_walk.bvh")), mech, "--map", str(mp),
                      "--length", "0.5", "-o", str(out))
    if not suggested:
        assert rc == 2 and "ambiguous" in err and not out.exists()
        return
    assert rc == 0, err
    warn = [ln for ln in err.splitlines() if "cannot nest" in ln]
    assert len(warn) == 1 and "2 pairs" in warn[0] and "(Neck -> Neck, Head -> Head)" in warn[0], err
    pair = {(j["a"], j["b"]) for j in json.loads((tmp_path / "m.report.json").read_text())["joints"]}
    assert {("LeftShoulder", "Shoulder.L"), ("RightArm", "UpperArm.R"), ("Spine1", "Chest")} <= pair
    assert ("Neck", "Neck") not in pair
