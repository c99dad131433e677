"""A figure drawn as its skeleton stands on the ground: End Sites are drawn as
bones, and the ground sits at the lowest vertex the GPU draws.

Before, the bones to End Sites were not drawn while the ground was measured
with them, so a BVH figure floated above the ground by its toe (or paw)
length.  The lowest vertex is computed as the skeleton's vertex shader does, in
float32 from the instance rows the drawer uploads, so it is compared within
float32."""

import numpy as np
import pytest

from morphplayer.core.fk import end_site_positions, fk
from morphplayer.resources import assets_dir
from tests.conftest import data_file


def _drawn_vertices(skeletons) -> np.ndarray:
    """``(V, 3)`` world positions of every vertex drawn (bones, End Site bones,
    joint spheres) of these SkeletonDraws, computed as ``solid_vert.glsl`` does
    (``a_model * vec4(a_position, 1)``) in float32, from the float32 instance
    rows the drawer uploads and the shapes' float32 vertex buffers."""
    from morphplayer.render.skeleton_draw import SkeletonDrawer, draw_matrices, icosphere, octahedron
    out = []
    for s in skeletons:
        bones, joints = draw_matrices(s)
        for (pos, _), models in ((octahedron(), bones), (icosphere(1), joints)):
            if not len(models):
                continue
            inst = SkeletonDrawer._pack(models, np.asarray(s.color, np.float64))   # exactly draw()'s rows
            model = inst[:, :16].reshape(-1, 4, 4).transpose(0, 2, 1)              # column-major -> rows
            v = np.concatenate([pos, np.ones((len(pos), 1), np.float32)], 1)
            out.append(np.einsum("bij,vj->bvi", model, v, dtype=np.float32)[..., :3].reshape(-1, 3))
    return np.concatenate(out).astype(np.float64)


def _tol(extent):
    """A few float32 ulps of the largest coordinate drawn: a float32 model
    matrix times a float32 vertex (a handful of roundings each)."""
    return float(8 * np.finfo(np.float32).eps * extent)


@pytest.mark.parametrize("spec", ["dog", "bvh/02_01.bvh", "bvh/01_01.bvh"])
def test_a_bvh_skeleton_stands_on_the_ground(spec):
    from morphplayer.render.scene import _poses
    from tests.render.scenes import frames_from_scene
    from tests.render.scenes import load_scene
    path = assets_dir() / "dog.bvh" if spec == "dog" else data_file(spec)
    if not path.exists():
        pytest.skip(f"{path} not found")
    scene = load_scene(str(path))
    c = scene.characters[0]
    skel = c.motion.skeleton
    assert len(skel.end_parents) >= 4                     # feet, hands/paws, head
    times = np.linspace(0.0, scene.duration, 9)           # where the scene measures its ground
    frames = frames_from_scene(scene, times)
    wr, wp, _ = _poses(c, times)
    ends = end_site_positions(skel, wr, wp)
    size = float(np.ptp(wp.reshape(-1, 3), axis=0).max())
    extent = float(np.abs(wp).max())
    lows = []
    for k, f in enumerate(frames):
        assert f.ground_height == scene.ground_height
        v = _drawn_vertices(f.skeletons)
        lows.append(v[:, 1].min())
        # every End Site is the tip of a drawn bone
        d = np.linalg.norm(v[None, :, :] - ends[k][:, None, :], axis=-1).min(axis=1)
        assert d.max() <= _tol(extent), d
    # the figure touches the ground at its lowest frame, and never sinks below it
    assert min(lows) == pytest.approx(scene.ground_height, abs=_tol(extent))
    # the End Sites are what reaches down there: the feet's tips, not a sphere dipped below them
    assert ends[..., 1].min() - scene.ground_height < 0.02 * size


def test_the_morph_skeleton_draws_end_sites_and_stands_on_the_ground():
    """The meta-skeleton (two BVHs, no meshes): before the window its End Site
    bones end at A's End Sites, after it at B's; the ground measured for the
    morph is the lowest vertex drawn."""
    from morphplayer.io.mapfile import read_mapfile
    from morphplayer.player.session import Character, Session
    from morphplayer.render.session_frames import measure_session, meta_skeleton_draw
    from morphplayer.io.bvh import read_bvh
    a, b = read_bvh(assets_dir() / "dog.bvh"), read_bvh(assets_dir() / "human.bvh")
    s = Session(Character(a), Character(b), read_mapfile(assets_dir() / "dog_to_human.map.json"))
    ground, _ = measure_session(s)
    size = max(a.skeleton.height(), b.skeleton.height())
    lows, extent = [], 0.0
    times = np.unique(np.concatenate([np.linspace(0.0, s.duration, 9), s.window]))
    for t in times:
        f = s.evaluate(float(t))
        v = _drawn_vertices([meta_skeleton_draw(s, f)])
        if f.w in (0.0, 1.0):  # the ground is where each figure is itself
            lows.append(v[:, 1].min())
        extent = max(extent, float(np.abs(v).max()))
    assert min(lows) == pytest.approx(ground, abs=_tol(extent))
    from morphplayer.core.morph import yaw_matrix
    yaw, shift = s.realignment
    for t, side, m in ((0.5 * s.plan.start, 0, a), (s.plan.end + 0.1, 1, b)):
        f = s.evaluate(t)
        # the side's own FK at the clip time shown, placed as the session places it (B re-aligned)
        lr, rp, lp = m.sample(np.array([(f.a_time, f.b_time)[side]]))
        wr, wp = fk(m.skeleton, lr, rp, lp)
        ends = end_site_positions(m.skeleton, wr, wp)[0]
        if side == 1:
            wp, ends = wp @ yaw_matrix(yaw).T + shift, ends @ yaw_matrix(yaw).T + shift
        node = (s.meta.node_a, s.meta.node_b)[side]
        travel = f.world_pos[node[0]] - wp[0, 0]       # a looping clip's cycles walked on
        wp, ends = wp + travel, ends + travel
        assert np.abs(f.world_pos[node] - wp[0]).max() < 1e-9 * size
        # each of the side's End Sites is the tip of a drawn bone
        drawn = meta_skeleton_draw(s, f).end_positions
        assert np.linalg.norm(drawn[:, None] - ends[None], axis=-1).min(axis=0).max() < 1e-9 * size


def test_the_morph_skeleton_is_drawn_only_while_the_side_without_a_mesh_shows():
    """The dog as a BVH (no mesh) into the man with his mesh: the meta-skeleton
    stands in for the dog until the morph ends, then the man's mesh is drawn
    alone (a game rig's skeleton has IK controls and poles lying about its
    feet: they were drawn over the mesh to the end of the clip)."""
    from morphplayer.io.bvh import read_bvh
    from morphplayer.io.mapfile import read_mapfile
    from morphplayer.player.scene import load_character
    from morphplayer.player.session import Character, Session
    from morphplayer.render.session_frames import session_frame
    a = Character(read_bvh(assets_dir() / "dog.bvh"))
    b = load_character(str(assets_dir() / "human.glb") + "#Walk", key="b")
    assert a.mesh is None and b.mesh is not None
    s = Session(a, b, read_mapfile(assets_dir() / "dog_to_human.map.json"))
    before = session_frame(s, 0.5 * s.plan.start)
    inside = session_frame(s, 0.5 * (s.plan.start + s.plan.end))
    after = session_frame(s, s.plan.end + 0.5 * (s.duration - s.plan.end))
    assert len(before.skeletons) == 1 and before.characters == []
    assert len(inside.skeletons) == 1 and len(inside.characters) == 1
    assert after.skeletons == [] and len(after.characters) == 1
    assert len(session_frame(s, s.duration, skeleton=True).skeletons) == 1  # the caller can still ask


def test_the_ground_of_a_morph_is_where_each_figure_stands_on_its_own():
    """The built-in dog (0.75 m) into Quaternius' knight (5.4 m): mid-morph the
    knight's big head, grown on the dog's neck, dips 1.1 m below the floor; the
    ground measured for the capture is still the figures' own floor (it was that
    dip, so the dog and the knight floated 1.1 m above it for the whole clip)."""
    import warnings
    from morphplayer.core.correspondence import Mapping
    from morphplayer.core.skinning import skin_vertices
    from morphplayer.player.scene import load_character
    from morphplayer.player.session import Session, TransitionSettings
    from morphplayer.render.session_frames import measure_session
    knight = data_file("corpus/files/quaternius_knight.glb")
    pairs = [("Hips", "Body"), ("Spine", "Hips"), ("Spine1", "Abdomen"), ("Chest", "Torso"), ("Neck", "Neck"),
             ("Head", "Head")]
    for s, t in (("Left", "L"), ("Right", "R")):
        pairs += [(f"Front{s}Shoulder", f"Shoulder.{t}"), (f"Front{s}Upper", f"UpperArm.{t}"),
                  (f"Front{s}Lower", f"LowerArm.{t}"), (f"Front{s}Wrist", f"Palm.{t}"),
                  (f"Hind{s}Upper", f"UpperLeg.{t}"), (f"Hind{s}Lower", f"LowerLeg.{t}")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = load_character(str(assets_dir() / "dog.glb") + "#Walk", key="a")
        b = load_character(f"{knight}#HumanArmature|Walking", key="b")
    s = Session(a, b, Mapping(tuple(pairs)), TransitionSettings((78, 13), 1.0))
    ground, _ = measure_session(s)
    own, inside = [], []
    for t in np.linspace(0.0, s.duration, 41):
        f = s.evaluate(float(t))
        low = min(float(skin_vertices(c.mesh, cf.skin)[:, 1].min())
                  for c, cf in zip(s.characters, f.characters) if cf.weight > 0)
        (own if f.w in (0.0, 1.0) else inside).append(low)
    size = b.motion.skeleton.size()
    assert min(inside) < ground - 0.1 * size          # the dip this is about
    assert abs(min(own) - ground) < 0.02 * size        # 41 samples find a little lower than the 9 (+2) measured
    assert ground > -0.02 * size                       # both figures' floors are near y = 0


def test_two_figures_side_by_side_stand_on_one_floor():
    """A scene of MakeHuman's walk (Z up, dm: its feet 0.9 m below its root at
    the origin) and a CMU walk (feet at 0) with no morph: side by side, each
    figure's lowest drawn point over the clip is on the one ground (the CMU man
    stood 0.9 m in the air)."""
    from morphplayer.render.scene import _poses, _skeleton_draw, place_characters
    from morphplayer.io.clip_scene import Scene, load_scene_character
    from morphplayer.render.skeleton_draw import lowest_point
    mh, cmu = data_file("corpus/files/makehuman_mhx_walk1.bvh"), data_file("bvh/cmu_12_01_walk.bvh")
    scene = Scene(mh.parent, [load_scene_character("a", str(mh), None, mh),
                              load_scene_character("b", str(cmu), None, cmu)])
    place_characters(scene)
    times = np.linspace(0.0, scene.duration, 9)
    for c in scene.characters:
        wr, wp, _ = _poses(c, times)
        low = lowest_point([_skeleton_draw(c, wr[k], wp[k]) for k in range(len(times))])
        assert low == pytest.approx(scene.ground_height, abs=1e-9 * scene.scale), c.key
    a, b = scene.characters
    assert abs(a.offset[1] - b.offset[1]) > 0.8  # the two files' floors are 0.9 m apart
