"""glTF animations -> :class:`Motion` (internal to :mod:`morphplayer.io.gltf`,
whose docstring states the conventions).

``read_animations(doc, nodes, rig, skel, fps) -> {name: Motion}`` in file
order.  Each animation is resampled at ``F = resample_count(t_last, fps)``
frames spread evenly over ``[0, t_last]`` (absolute times; the rate is
:func:`fit_rate`'s, so the last frame is the last key).  A sampler holds key
times ``(K,)`` and values ``(K, C)`` (LINEAR/STEP) or ``(K, 3, C)``
(CUBICSPLINE: in-tangent, value, out-tangent); rotations are converted to
wxyz on read.  Channels are sampled into node TRS ``(F, J, 3/4)`` in skeleton
order, the animated ancestors above the skeleton into ``(F, 4, 4)`` world
matrices per folded joint, and :meth:`.gltf_rig.Rig.pose` turns them into
the Motion's ``local_rot (F, J, 4)``, ``root_pos (F, 3)``, optional
``local_pos (F, J, 3)`` and ``local_scale (F, J, 3)``.
"""
from __future__ import annotations

import warnings

import numpy as np

from ..core.motion import Motion, MotionError, fit_rate, resample_count
from ..core.quat import qnormalize, qslerp
from ..core.skeleton import Skeleton
from ..core.transforms import compose_trs
from .gltf_file import GltfWarning
from .gltf_morph import target_count, weight_sampler
from .gltf_nodes import Nodes
from .gltf_rig import Rig
from .readfile import MAX_SAMPLES, SAMPLE_BYTES

_MAX_FRAMES = 1_000_000  # 9 hours at 30 fps: a longer clip is a broken time accessor


def _sample(times, values, interp, t, is_rot):
    """Evaluate one sampler at times ``t (F,)``: ``(F, C)``.

    times ``(K,)`` increasing; values ``(K, C)`` (LINEAR/STEP) or ``(K, 3, C)``
    (CUBICSPLINE: in-tangent, value, out-tangent).  Rotations are wxyz.
    """
    K = times.shape[0]
    if K == 1:
        v = values[:, 1] if interp == "CUBICSPLINE" else values
        return np.broadcast_to(v[0], (t.shape[0], v.shape[-1])).copy()
    if interp == "STEP":
        i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, K - 1)
        return values[i].copy()
    i0 = np.clip(np.searchsorted(times, t, side="right") - 1, 0, K - 2)
    t0, t1 = times[i0], times[i0 + 1]
    dt = t1 - t0
    u = np.clip((t - t0) / np.where(dt > 0, dt, 1.0), 0.0, 1.0)
    if interp == "LINEAR":
        if is_rot:
            return qslerp(values[i0], values[i0 + 1], u)
        return values[i0] + (values[i0 + 1] - values[i0]) * u[:, None]
    # CUBICSPLINE: p(u) = h00 v0 + h10 dt b0 + h01 v1 + h11 dt a1 (glTF spec).
    u2, u3 = u * u, u * u * u
    h00 = 2 * u3 - 3 * u2 + 1
    h10 = u3 - 2 * u2 + u
    h01 = -2 * u3 + 3 * u2
    h11 = u3 - u2
    v0, b0 = values[i0, 1], values[i0, 2]
    v1, a1 = values[i0 + 1, 1], values[i0 + 1, 0]
    d = dt[:, None]
    out = h00[:, None] * v0 + (h10[:, None] * d) * b0 + h01[:, None] * v1 + (h11[:, None] * d) * a1
    return qnormalize(out) if is_rot else out


def _read_sampler(doc, anim_i, s_i, smp, path):
    where = f"animations[{anim_i}].samplers[{s_i}]"
    interp = smp.get("interpolation", "LINEAR")
    if interp not in ("LINEAR", "STEP", "CUBICSPLINE"):
        doc.fail(f"{where}: interpolation {interp!r} unknown")
    times = doc.accessor(smp.get("input"), where + " input", ("SCALAR",))[:, 0]
    if np.any(np.diff(times) < 0):
        k = int(np.nonzero(np.diff(times) < 0)[0][0]) + 1
        doc.fail(f"{where}: key times decrease at key {k} ({times[k - 1]} then {times[k]})")
    C = 4 if path == "rotation" else 3
    vals = doc.accessor(smp.get("output"), where + " output", ("VEC4",) if C == 4 else ("VEC3",))
    K = times.shape[0]
    mult = 3 if interp == "CUBICSPLINE" else 1
    if vals.shape[0] != K * mult:
        doc.fail(f"{where}: {vals.shape[0]} output values for {K} key times "
                 f"({interp} needs {K * mult})")
    if C == 4:
        vals = vals[:, [3, 0, 1, 2]]
        if interp != "CUBICSPLINE":
            if np.any(np.linalg.norm(vals, axis=1) < 1e-6):
                doc.fail(f"{where}: output holds a zero quaternion")
            vals = qnormalize(vals)
    if interp == "CUBICSPLINE":
        vals = vals.reshape(K, 3, C)
    return times, vals, interp


def _unique_anim_names(anims):
    out, used = [], set()
    for i, a in enumerate(anims):
        n = a.get("name") if isinstance(a, dict) else None
        n = n if isinstance(n, str) and n else f"animation{i}"
        if n in used:
            n2, k = f"{n}_{i}", 1
            while n2 in used:
                n2, k = f"{n}_{i}_{k}", k + 1
            n = n2
        used.add(n)
        out.append(n)
    return out


def read_animations(doc, nodes: Nodes, rig: Rig, skel: Skeleton, fps: float,
                    morph_out: dict | None = None) -> dict:
    """``{name: Motion}``; with ``morph_out``, the ``weights`` channels of
    nodes with morph targets go there as ``{name: {node: (F, T_node)}}``
    sampled on the Motion's frames (the mesh reader maps nodes to slots)."""
    anims = doc.array("animations")
    names = _unique_anim_names(anims)
    # Nodes whose channels matter: skeleton joints and the folded ancestors.
    anc_nodes = sorted({a for k in rig.folded for a in rig.fold_chain[k]})
    t_rest, r_rest = rig.rest_trs()
    size = max(skel.height(), 1e-9)
    out = {}
    for ai, an in enumerate(anims):
        if not isinstance(an, dict):
            doc.fail(f"animations[{ai}] is not an object")
        smps = an.get("samplers", [])
        chans = an.get("channels", [])
        if not isinstance(smps, list) or not isinstance(chans, list):
            doc.fail(f"animations[{ai}]: samplers/channels are not arrays")
        used, wused = [], []
        tmax = 0.0
        for ci, ch in enumerate(chans):
            if not isinstance(ch, dict) or not isinstance(ch.get("target"), dict):
                doc.fail(f"animations[{ai}].channels[{ci}] has no target")
            tgt = ch["target"]
            node, path = tgt.get("node"), tgt.get("path")
            if path not in ("translation", "rotation", "scale", "weights"):
                doc.fail(f"animations[{ai}].channels[{ci}]: target path {path!r} unknown")
            if node is None:
                continue
            if not isinstance(node, int) or isinstance(node, bool) or not 0 <= node < nodes.N:
                doc.fail(f"animations[{ai}].channels[{ci}]: node {node!r} out of range")
            if path == "weights":
                T = target_count(doc, node) if morph_out is not None else 0
                si = ch.get("sampler")
                if T and isinstance(si, int) and not isinstance(si, bool) and 0 <= si < len(smps) \
                        and isinstance(smps[si], dict):
                    times, vals, interp = weight_sampler(doc, f"animations[{ai}].samplers[{si}]", smps[si], T)
                    tmax = max(tmax, float(times[-1]))
                    wused.append((node, times, vals, interp))
                elif T:
                    doc.fail(f"animations[{ai}].channels[{ci}]: sampler {si!r} out of range")
                continue
            if node not in rig.jindex and node not in anc_nodes:
                continue  # outside the skeleton
            si = ch.get("sampler")
            if not isinstance(si, int) or isinstance(si, bool) or not 0 <= si < len(smps) or not isinstance(smps[si], dict):
                doc.fail(f"animations[{ai}].channels[{ci}]: sampler {si!r} out of range")
            times, vals, interp = _read_sampler(doc, ai, si, smps[si], path)
            tmax = max(tmax, float(times[-1]))
            used.append((node, path, times, vals, interp))
        F = resample_count(tmax, fps)
        # Checked before anything of size F is allocated: a 165 KB file with a
        # key at 1e4 s must not ask for gigabytes.
        if F > _MAX_FRAMES:
            doc.fail(f"animation {names[ai]!r} lasts {tmax:g} s: {F} frames at {fps:g} fps is more than "
                     f"the {_MAX_FRAMES} frames this tool accepts")
        if F * rig.J > MAX_SAMPLES:
            doc.fail(f"animation {names[ai]!r} lasts {tmax:g} s: {F} frames x {rig.J} joints = {F * rig.J} "
                     f"samples at {fps:g} fps, more than the {MAX_SAMPLES} (frames x joints) this tool holds "
                     f"(about {F * rig.J * SAMPLE_BYTES / 1e9:.1f} GB)")
        rate = fit_rate(tmax, F, fps)   # the last frame lands on the last key
        t = np.minimum(np.arange(F) / rate, tmax)
        if wused:
            nw = F * sum(v.shape[-1] for _, _, v, _ in wused)
            if nw > MAX_SAMPLES:   # checked before the weights are sampled
                doc.fail(f"animation {names[ai]!r}: {F} frames x {nw // F} morph weights = {nw} samples, "
                         f"more than the {MAX_SAMPLES} this tool holds")
            morph_out[names[ai]] = {node: _sample(times, vals, interp, t, False)
                                    for node, times, vals, interp in wused}
        tr = np.broadcast_to(t_rest, (F, rig.J, 3)).copy()
        rr = np.broadcast_to(r_rest, (F, rig.J, 4)).copy()
        anc_t = {a: np.broadcast_to(nodes.t[a], (F, 3)).copy() for a in anc_nodes}
        anc_r = {a: np.broadcast_to(nodes.r[a], (F, 4)).copy() for a in anc_nodes}
        anc_s = {}   # ancestors whose scale is animated
        anc_animated = False
        trans_animated = np.zeros(rig.J, bool)
        scale = None
        for node, path, times, vals, interp in used:
            if path == "scale":
                v = _sample(times, vals, interp, t, False)
                if node in rig.jindex:
                    # Relative to the uniform rest scale baked into the offsets
                    # (see Motion.local_scale): exact glTF skinning when the
                    # rest scale is uniform, as the module doc explains.
                    k = rig.jindex[node]
                    if scale is None:
                        scale = np.ones((F, rig.J, 3))
                    scale[:, k] = v / (rig.s_uni[k] if rig.s_uni[k] != 0 else 1.0)
                    continue
                anc_s[node] = v       # above the skeleton: folded into the root below
                anc_animated = True
                continue
            v = _sample(times, vals, interp, t, path == "rotation")
            if node in rig.jindex:
                k = rig.jindex[node]
                if path == "rotation":
                    rr[:, k] = v
                else:
                    tr[:, k] = v
                    trans_animated[k] = True
            else:
                anc_animated = True
                (anc_r if path == "rotation" else anc_t)[node][:] = v
        anc_world = None
        if anc_animated:
            anc_world = {}
            for k in rig.folded:
                m = np.broadcast_to(np.eye(4), (F, 4, 4)).copy()
                for a in rig.fold_chain[k]:
                    loc = compose_trs(anc_t[a], anc_r[a], anc_s.get(a, nodes.s[a])) if a in anc_t else nodes.local(a)
                    m = m @ loc
                anc_world[k] = m
        rot, lt, _ = rig.pose(tr, rr, anc_world)
        if anc_s:
            # An animated scale above the skeleton scales each folded joint's
            # frame by its ratio to the rest (uniform: its geometric mean).
            for k in rig.folded:
                sv = np.linalg.svd(anc_world[k][:, :3, :3], compute_uv=False)
                rest = np.cbrt(abs(np.linalg.det(rig.anc_world_rest(k)[:3, :3])))
                if np.abs(sv.max(1) - sv.min(1)).max() > 1e-4 * max(sv.max(), 1e-12):
                    warnings.warn(f"{doc.path}: animation {names[ai]!r} scales the nodes above joint "
                                  f"{rig.names[k]!r} non-uniformly; applied as a uniform scale",
                                  GltfWarning, stacklevel=3)
                ratio = np.cbrt(np.prod(sv, axis=1)) / (rest if rest > 0 else 1.0)
                if np.abs(ratio - 1.0).max() > 0:
                    if scale is None:
                        scale = np.ones((F, rig.J, 3))
                    scale[:, k] *= ratio[:, None]
        local_pos = None
        nonroot = trans_animated.copy()
        nonroot[0] = False
        if np.any(nonroot):
            dev = np.abs(lt[:, nonroot] - skel.offsets[nonroot]).max()
            if dev > 1e-5 * size:
                local_pos = lt
        if scale is not None and np.abs(scale - 1.0).max() <= 1e-4:
            # Channels that hold the rest scale (Blender and Godot bake one on
            # every bone, off by float32 noise up to ~1e-5: 0.01 mm on a 1 m
            # figure): keep the rigid path.
            scale = None
        try:
            out[names[ai]] = Motion(skel, rate, rot, lt[:, 0].copy(), local_pos, names[ai], scale)
        except MotionError as e:
            doc.fail(f"animation {names[ai]!r}: {e}")
    return out
