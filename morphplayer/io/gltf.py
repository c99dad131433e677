"""glTF 2.0 / GLB reader: skins -> Skeleton, animations -> Motion, skinned mesh.

``read_gltf(path, fps=30.0) -> GltfAsset``.  The choices made here, all of
which the tests check:

Skeleton
    The joints of one skin (the skin of the first skinned mesh node met in the
    default scene, else ``skins[0]``) and of the scene's other skins that
    share a joint with it (one character's body parts, as VRM avatars have
    them; a skin sharing none is another character, left out); a file
    without skins uses the nodes of
    its VRM ``humanBones`` map -- a ``.vrma`` VRM Animation -- or else every
    node of the scene), plus the fewest ancestor nodes that join them into one tree
    (the nodes on the paths from each joint up to their lowest common
    ancestor; joints under different top-level nodes get a synthetic root
    ``"__root__"``).  Depth-first pre-order following the nodes' ``children``
    order, so ``parents[j] < j``.  ``GltfAsset.joint_nodes[j]`` is the glTF
    node of joint ``j`` (-1 for a synthetic root).

    Rest pose = the nodes' TRS at load: ``rest_rot`` the node rotations,
    ``offsets`` the node translations.  The transforms of non-joint ancestors
    of the skeleton root (CesiumMan's Z-up-to-Y-up node, Blender's Armature)
    are *folded into the root*: its rest rotation becomes ``Q_anc * r`` and its
    offset ``G_anc @ t``, so the skeleton's space is the glTF scene's world
    space (Y up) and FK of the rest pose reproduces the glTF world matrices of
    the joint nodes.  Animated ancestors are folded the same way per frame.

    Scale: skeletons here are rigid.  A uniform scale (of an ancestor or of a
    joint) is baked into the offsets of everything below it, which is exact;
    a non-uniform one is approximated by its geometric mean (with a
    :class:`GltfWarning`).  The inverse bind matrices are re-expressed so that
    skinning with our FK reproduces glTF's skinning exactly at the rest pose
    whatever the scales.  Animated ``scale`` channels of joints become the
    motion's ``local_scale`` (relative to the rest scale; None when no joint
    scales), which FK and skinning apply exactly, so skinning matches glTF's
    at every frame when the rest scales are uniform; an animated scale of
    the nodes above the skeleton scales the folded joints' frames by its
    ratio to the rest (uniform; a non-uniform one by its geometric mean,
    with a warning).

Animations
    Every glTF animation, resampled at about ``fps``: ``round(t_last * fps)
    + 1`` frames spread evenly over ``[0, t_last]`` (as
    :meth:`Motion.resampled` does), so the last frame is the last key and a
    looping clip stays seamless; the Motion's rate is that spacing (Fox's
    0.7083 s Walk: 22 frames at 29.65 fps; at exactly 30 fps it ended 0.008 s
    short of its last key and popped at every loop).  Times are absolute (a
    clip whose first key is at 0.04 s holds its first key before it).  LINEAR (slerp for rotations),
    STEP and CUBICSPLINE (Hermite, tangents times the key interval, rotations
    normalised).  Channels on nodes outside the skeleton and its ancestors,
    and ``weights`` channels, are ignored.  Joints not animated keep their rest
    TRS.  ``root_pos`` is the root's (folded) translation; when a non-root
    joint's animated translation departs from its rest offset (by more than
    1e-5 of the skeleton's size) the motion carries ``local_pos``.  Unnamed
    animations are ``"animation<i>"``; repeated names get ``"_<i>"``.

Skinned mesh
    All primitives of every mesh node using those skins, concatenated
    (material: the first primitive's).  ``JOINTS_n``/``WEIGHTS_n`` sets are
    joined (K = 4 per set), joint indices mapped to skeleton joints, weights
    repaired and normalised (:func:`.gltf_mesh.repair_weights`: NaN, inf and
    negative weights are zeroed, one warning counts the vertices; a vertex
    with no weight left is bound to its strongest influence or the skin's
    root joint).  Draco-compressed primitives are decoded
    (:mod:`.gltf_draco`).
    glTF ignores a skinned mesh node's own transform and skins mesh-space
    vertices with ``G_j @ IBM_j``.  We bake one matrix ``B`` into the
    vertices -- the common value of ``G_j @ IBM_j`` at rest when all joints
    agree (the usual case: rest pose = bind pose), else the mesh node's world
    matrix -- and store ``inverse_bind[j] = inv(F_j) @ G_j @ IBM_j @ inv(B)``
    (``F_j`` our FK rest matrix); each skin bakes its own ``B``, and skins
    sharing a joint must agree on its ``inverse_bind`` (else the later one's
    meshes are left out, with a warning).  Then skinning with our FK gives exactly
    glTF's result at any pose we can represent, and ``F_j @ inverse_bind[j] =
    I`` at rest whenever the file's rest pose is its bind pose.  Missing
    normals stay None (glTF asks for flat shading, which the renderer does
    from screen-space derivatives) unless only some primitives lack them.
    ``GltfAsset.bind_matrix`` records ``B``.

Names
    Unnamed joint nodes are ``"joint_<node index>"``; a name used twice keeps
    its first use and later ones become ``"<name>_<node index>"``.

Safety
    Buffer and image URIs are ``data:`` URIs or paths that must resolve inside
    the file's folder (:func:`morphplayer.errors.safe_child_path`).  Every
    index, offset and length is checked; bad input raises
    :class:`~morphplayer.errors.InputError` naming the file (and the JSON line
    for a ``.gltf`` that is not JSON).

Layout: this module (:class:`GltfAsset`, :func:`read_gltf`: which skins and
nodes make the character, and the assembly), :mod:`.gltf_file` (GLB/JSON
container, buffers, accessors, images), :mod:`.gltf_nodes` (the node tree,
the scene's nodes, skins), :mod:`.gltf_rig` (the skeleton: joint set,
folding, scale), :mod:`.gltf_anim` (samplers, resampling -> Motion) and
:mod:`.gltf_mesh` (primitives, materials, the skinned mesh).

The JSON is read with the standard ``json`` module rather than pygltflib's
dataclass model: pygltflib takes ~50 ms to build its objects for Fox.glb's
16 KB of JSON, more than all the rest of the load together (pygltflib is
still what the tests use to *write* small glTF files).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..core.fk import fk, world_matrices
from ..core.skeleton import Skeleton
from ..errors import InputError
from ..core.skinning import SkinnedMesh
from .gltf_anim import read_animations
from .gltf_file import GltfFile, GltfWarning, open_gltf
from .gltf_mesh import build_skinned_mesh, merge_primitives, read_primitive, rigid_groups, transform_normals
from .gltf_nodes import Nodes, checked_skin, human_bone_nodes, scene_nodes
from .gltf_rig import Rig
from .mesh import StaticMesh

__all__ = ["read_gltf", "GltfAsset", "GltfWarning"]


@dataclass(eq=False)
class GltfAsset:
    """What :func:`read_gltf` returns (see the module docstring for semantics).

    - ``skeleton``: the skin's joints (+ joining ancestors), world space;
    - ``animations``: name -> :class:`Motion` at the requested fps, file order;
    - ``mesh``: the skinned mesh or None;
    - ``static_meshes``: meshes of nodes without a skin, in world space at rest;
    - ``joint_nodes (J,)``: glTF node index of each joint (-1: synthetic root);
    - ``bind_matrix (4, 4)``: the matrix baked into the mesh's positions.
    """
    path: Path
    skeleton: Skeleton
    animations: dict = field(default_factory=dict)
    mesh: SkinnedMesh | None = None
    static_meshes: list = field(default_factory=list)
    joint_nodes: np.ndarray = None
    bind_matrix: np.ndarray = None


# ------------------------------------------------------------------ public
def read_gltf(path, fps: float = 30.0) -> GltfAsset:
    """Load a ``.glb``/``.gltf`` file (see the module docstring).

    fps: frame rate the animations are resampled at (> 0).
    Raises :class:`~morphplayer.errors.InputError` for bad input.
    """
    path = Path(path)
    if not (np.isfinite(fps) and fps > 0):
        raise InputError(path, f"fps must be a positive number, got {fps}")
    doc = open_gltf(path)
    try:
        return _read(doc, float(fps))
    except InputError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError) as e:
        # Safety net for JSON shapes the explicit checks above do not cover.
        raise InputError(path, f"malformed glTF ({type(e).__name__}: {e})") from None


def _character(doc: GltfFile, nodes: Nodes, scene: list, mesh_nodes: list):
    """Which skins and nodes are the character's.

    Returns ``(skin_i, char_skins, joints)``: the loaded skin's index (the
    first skinned mesh node's in scene order, else ``skins[0]``, else None),
    ``{skin index: skin}`` for it and the scene skins that share a joint with
    it (grown to a fixed point), and the joint nodes of them all (first
    skin's order, then each added skin's new ones); without a skin, the VRM
    humanoid bones, else the scene's nodes, else every node.
    """
    skins = doc.array("skins")
    skin_i = None
    for n in mesh_nodes:
        if "skin" in doc.js["nodes"][n]:
            skin_i = doc.js["nodes"][n]["skin"]
            break
    if skin_i is None and skins:
        skin_i = 0
    char_skins = {}   # skin index -> skin: the loaded one and those sharing its bones
    if skin_i is not None:
        skin = checked_skin(doc, nodes, skin_i)
        char_skins[skin_i] = skin
        joints = list(skin["joints"])
        # Other skins of meshes in the scene that share a joint with these are
        # the same character's (VRM avatars: one skin per body part).
        grew = True
        while grew:
            grew = False
            for n in mesh_nodes:
                si = doc.js["nodes"][n].get("skin")
                if si is None or si in char_skins:
                    continue
                other = checked_skin(doc, nodes, si)
                if set(other["joints"]) & set(joints):
                    char_skins[si] = other
                    joints += [j for j in other["joints"] if j not in set(joints)]
                    grew = True
    else:
        joints = human_bone_nodes(doc, nodes) or list(scene) or list(range(nodes.N))
    return skin_i, char_skins, joints


def _read(doc: GltfFile, fps: float) -> GltfAsset:
    """The assembly: nodes -> character -> skeleton, animations, meshes."""
    nodes = Nodes(doc)
    if nodes.N == 0:
        doc.fail("file has no nodes")
    scene = scene_nodes(doc, nodes)
    mesh_nodes = [n for n in scene if "mesh" in doc.js["nodes"][n]]
    skin_i, char_skins, joints = _character(doc, nodes, scene, mesh_nodes)
    rig = Rig(doc, nodes, joints)
    skel = rig.skeleton()
    asset = GltfAsset(doc.path, skel, joint_nodes=rig.order.copy())
    morph_channels = {}   # animation name -> {node: (F, T_node) weights}
    asset.animations = read_animations(doc, nodes, rig, skel, fps, morph_channels)

    # Our FK rest matrices F_j and glTF's G_j (with the scale we fold out).
    wr, wp = fk(skel, skel.rest_rot, skel.offsets[0])
    F = world_matrices(wr, wp)
    G = rig.gltf_world_rest()
    Finv = np.linalg.inv(F)

    static, rigid = [], []   # rigid: (node, primitives) of the unskinned mesh nodes
    groups = {}   # skin index -> (skin_i, skin, primitives, first mesh node)
    for n in mesh_nodes:
        nd = doc.js["nodes"][n]
        mi = nd["mesh"]
        m = doc.item("meshes", mi, f"nodes[{n}]")
        prs = m.get("primitives")
        if not isinstance(prs, list) or not prs:
            doc.fail(f"meshes[{mi}] has no primitives")
        uses_skin = nd.get("skin") in char_skins
        prims = []
        for pi, pr in enumerate(prs):
            if not isinstance(pr, dict):
                doc.fail(f"meshes[{mi}].primitives[{pi}] is not an object")
            p = read_primitive(doc, mi, pi, pr, uses_skin)
            if p is not None:
                p["morph_node"] = n
                prims.append(p)
        if not prims:
            continue
        if uses_skin:
            g = groups.setdefault(nd["skin"], (nd["skin"], char_skins[nd["skin"]], [], n))
            g[2].extend(prims)
        elif "skin" in nd:
            warnings.warn(f"{doc.path}: mesh node {n} uses skins[{nd['skin']}], not the loaded "
                          f"skins[{skin_i}]; it is left out", GltfWarning, stacklevel=3)
        else:
            rigid.append((n, prims))
            merged = merge_primitives(doc, prims, False)
            w = nodes.world(n)
            p = merged["positions"] @ w[:3, :3].T + w[:3, 3]
            nr = None if merged["normals"] is None else transform_normals(w, merged["normals"])
            static.append(StaticMesh(positions=p.astype(np.float32),
                                     triangles=merged["triangles"].astype(np.int32),
                                     normals=None if nr is None else nr.astype(np.float32),
                                     color=merged["base_color"],
                                     name=str(m.get("name") or nd.get("name") or f"mesh{mi}")))
    asset.static_meshes = static

    if not groups:
        groups = rigid_groups(rig, rigid)
    if groups:
        # The loaded skin first: its B is the asset's bind matrix.
        order = sorted(groups.values(), key=lambda g: g[0] != skin_i)
        asset.mesh, asset.bind_matrix = build_skinned_mesh(doc, rig, skel, order, nodes, F, Finv, G)
    morph = None if asset.mesh is None else asset.mesh.morph
    if morph is not None:
        for name, by_node in morph_channels.items():
            m = asset.animations[name]
            if any(n in morph.slots for n in by_node):
                asset.animations[name] = replace(m, morph_weights=morph.weights_of(by_node, m.num_frames))
    return asset
