"""``transition -o OUT.glb`` writes both meshes, skinned as the player skins
them: the file's own glTF skinning (``W @ IBM`` of its animated joint nodes,
evaluated here from the JSON as any viewer does) gives A's mesh on A's own
clip before the window and B's mesh, rigidly re-aligned, on B's own clip
after it; the side not shown is collapsed (the Khronos validator's check:
tests/interop/test_transition_validator.py)."""
import json

import numpy as np
import pytest

from morphplayer.cli import main
from morphplayer.core.skinning import pose_skinning_matrices, skin_vertices
from morphplayer.core.transforms import compose_trs
from morphplayer.io.gltf_file import open_gltf
from morphplayer.player.scene import load_character
from tests.conftest import ROOT, data_file

pytestmark = pytest.mark.filterwarnings("ignore")
TOL = 1e-5


def _gltf_skinned(path, side: str, frame: int):
    """Vertices ``(V, 3)`` of mesh node ``side:*`` at key ``frame``, by glTF's rules."""
    doc = open_gltf(path)
    js = doc.js
    node = next(i for i, n in enumerate(js["nodes"]) if "mesh" in n and n.get("name", "").startswith(side + ":"))
    skin = js["skins"][js["nodes"][node]["skin"]]
    prim = js["meshes"][js["nodes"][node]["mesh"]]["primitives"][0]
    pos = doc.accessor(prim["attributes"]["POSITION"], "p")
    jt = doc.accessor(prim["attributes"]["JOINTS_0"], "j", integer=True)
    wt = doc.accessor(prim["attributes"]["WEIGHTS_0"], "w")
    ibm = doc.accessor(skin["inverseBindMatrices"], "ibm").reshape(-1, 4, 4).transpose(0, 2, 1)
    an = js["animations"][0]
    trs = {}
    for ch in an["channels"]:
        n = ch["target"]["node"]
        if n in skin["joints"]:
            v = doc.accessor(an["samplers"][ch["sampler"]]["output"], "v")[frame]
            trs.setdefault(n, {})[ch["target"]["path"]] = v
    W = []
    for n in skin["joints"]:
        t = trs[n]
        W.append(compose_trs(t["translation"][None], t["rotation"][None, [3, 0, 1, 2]], t["scale"][None])[0])
    S = np.asarray(W) @ ibm           # the skin's parent node has no transform
    m = np.einsum("vk,vkij->vij", wt, S[jt])
    return np.einsum("vij,vj->vi", m[:, :3, :3], pos) + m[:, :3, 3], prim


def _rigid_residual(p, q):
    """Largest distance left after the best rigid fit of ``p`` onto ``q``."""
    pc, qc = p - p.mean(0), q - q.mean(0)
    u, _, vt = np.linalg.svd(pc.T @ qc)
    d = np.sign(np.linalg.det(u @ vt))
    r = u @ np.diag([1, 1, d]) @ vt
    return float(np.abs(pc @ r - qc).max())


def test_transition_glb_holds_both_meshes(tmp_path, capsys):
    a, b = f"{data_file('gltf/Fox.glb')}#Walk", str(data_file("gltf/CesiumMan.glb"))
    out = tmp_path / "t.glb"
    assert main(["transition", a, b, "--map", str(ROOT / "tests" / "data" / "map_fox_cesiumman.json"),
                 "-o", str(out), "--quiet"]) == 0, capsys.readouterr().err
    rep = json.loads((tmp_path / "t.report.json").read_text())
    w = np.array(rep["weights"])
    first, last = 0, len(w) - 1
    assert w[first] == 0.0 and w[last] == 1.0
    for side, spec, frame, key in (("A", a, first, "a_time"), ("B", b, last, "b_time")):
        c = load_character(spec)
        t = rep[key][frame]
        lr, rp, lp = c.motion.sample(np.array(t))
        own = skin_vertices(c.mesh, pose_skinning_matrices(c.mesh, lr, rp, lp))
        got, _ = _gltf_skinned(out, side, frame)
        size = c.mesh.size()
        res = _rigid_residual(got, own)
        assert res <= TOL * size, (side, res / size)
        if side == "A":   # before the window A is not re-aligned at all
            assert np.abs(got - own).max() <= TOL * size
    # The side not shown is collapsed (every triangle of zero area).
    for side, frame in (("A", last), ("B", first)):
        got, prim = _gltf_skinned(out, side, frame)
        tri = open_gltf(out).accessor(prim["indices"], "i", integer=True).reshape(-1, 3)
        area = np.linalg.norm(np.cross(got[tri[:, 1]] - got[tri[:, 0]], got[tri[:, 2]] - got[tri[:, 0]]), axis=1)
        assert area.max() <= 1e-12
