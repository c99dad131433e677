"""Triangle health of the surface morph along the whole window, triangle by
triangle (issue 12: "in between no triangle flips or collapses").

The measure is exact per triangle, not a difference of shares: at each time
a triangle of side s counts as a flip where it is inverted in the morph
(face normal against its blended vertex normals, :func:`triangle_health`'s
test) while the mesh's own skinning at the same pose (``w`` = s) has it
sound, so the mesh's own skinning folds (a bent knee) are not charged to
the morph but none of them can offset a flip elsewhere.  The visible share
weights A's flips by ``1 - w`` and B's by ``w`` (the dither shows each side
that much).  Both pairs: the built-in dog -> man and Fox -> CesiumMan
(Khronos glTF, different topology, a flat-shaded coarse mesh)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from morphplayer.core.meta_mesh import build_meta_mesh, skin_meta_mesh

#: times inside the window tested (w in (0, 1) at each)
SAMPLES = 39


def _inverted(mm, p, n, side):
    tri = mm.triangles[mm.side[mm.triangles[:, 0]] == side]
    q = p[tri]
    fn = np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0])
    return np.einsum("tk,tk->t", fn, n[tri].sum(1)) < 0, 0.5 * np.linalg.norm(fn, axis=1)


def morph_flips(s, mm, samples=SAMPLES):
    """``(largest visible share, mean visible share, smallest area / size**2)``
    of triangles inverted beyond the own mesh's skinning at the same pose,
    over ``samples`` times strictly inside the window."""
    start, end = s.window
    shares, smallest = [], np.inf
    for u in np.linspace(0.0, 1.0, samples + 2)[1:-1]:
        f = s.evaluate(start + u * (end - start))
        assert 0.0 < f.w < 1.0
        sa, sb = f.characters[0].skin, f.characters[1].skin
        p, n = skin_meta_mesh(mm, sa, sb, f.w)
        size = float((p.max(0) - p.min(0)).max())
        share = 0.0
        for side in (0, 1):
            bad, area = _inverted(mm, p, n, side)
            own, _ = _inverted(mm, *skin_meta_mesh(mm, sa, sb, float(side)), side)
            share += (f.w if side else 1.0 - f.w) * np.count_nonzero(bad & ~own) / len(bad)
            smallest = min(smallest, float(area.min()) / size ** 2)
        shares.append(share)
    return max(shares), float(np.mean(shares)), smallest


def _build(s):
    from morphplayer.core.surface_morph import surface_morph
    return surface_morph(s.rig, [c.mesh for c in s.characters], [c.skin_binding() for c in s.characters],
                         use_cache=False)


def test_demo_flips_beyond_own_skinning_along_the_morph():
    """dog -> man: measured 0.085% of the visible triangles at worst, 0.017% on
    average (0.12% / 0.038% before the untangling's gradient descent, 0.21%
    / 0.073% before the partner weights were untangled with the positions
    and tested with the shader's normals); no collapse."""
    from morphplayer.player.scene import load_session
    from morphplayer.resources import assets_dir
    s = load_session(assets_dir() / "demo.scene.json")
    sm = _build(s)
    worst, mean, smallest = morph_flips(s, sm.mesh)
    assert worst < 0.0010 and mean < 0.0002, (worst, mean)
    assert smallest > 1e-10
    # the untangling is what holds it: the smoothed field alone flips more
    alone = morph_flips(s, build_meta_mesh(*[c.mesh for c in s.characters], sm.map))
    assert alone[1] > 2 * mean, (alone, mean)


def test_fox_to_cesium_man_flips_beyond_own_skinning_along_the_morph():
    """Fox -> CesiumMan: measured 0.49% at worst (a few of the Fox's 576
    coarse triangles at one pose), 0.047% on average (0.65% / 0.14% before
    the untangling's gradient descent, 0.87% / 0.18% before that); no
    collapse."""
    from morphplayer.io.mapfile import read_mapfile
    from morphplayer.player.scene import load_character
    from morphplayer.player.session import Session
    from tests.conftest import data_file
    fox, man = data_file("gltf/Fox.glb"), data_file("gltf/CesiumMan.glb")
    s = Session(load_character(f"{fox}#Walk", units="cm"), load_character(str(man), key="b"),
                read_mapfile(Path(__file__).resolve().parents[1] / "data" / "map_fox_cesiumman.json"))
    sm = _build(s)
    worst, mean, smallest = morph_flips(s, sm.mesh)
    assert worst < 0.0055 and mean < 0.0006, (worst, mean)
    assert smallest > 1e-10
    alone = morph_flips(s, build_meta_mesh(*[c.mesh for c in s.characters], sm.map))
    assert alone[1] > mean, (alone, mean)


def test_measure_counts_a_planted_flip():
    """The measure can fail: a triangle of A's whose two partner corners are
    swapped turns over on the way and is counted."""
    from morphplayer.player.scene import load_session
    from morphplayer.resources import assets_dir
    s = load_session(assets_dir() / "demo.scene.json")
    mm = _build(s).mesh
    start, end = s.window
    f = s.evaluate(start + 0.5 * (end - start))
    sa, sb = f.characters[0].skin, f.characters[1].skin
    w = 0.9
    bad, _ = _inverted(mm, *skin_meta_mesh(mm, sa, sb, w), 0)
    own, _ = _inverted(mm, *skin_meta_mesh(mm, sa, sb, 0.0), 0)
    t = int(np.nonzero(~bad & ~own)[0][0])
    i, j, _ = mm.triangles[t]
    pos = mm.positions.copy()
    pos[1, [i, j]] = pos[1, [j, i]]
    mm2 = type(mm)(**{**{k: getattr(mm, k) for k in mm.__dataclass_fields__}, "positions": pos})
    bad2, _ = _inverted(mm2, *skin_meta_mesh(mm2, sa, sb, w), 0)
    assert bad2[t] and np.count_nonzero(bad2 & ~own) > np.count_nonzero(bad & ~own)
