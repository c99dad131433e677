"""Foot contacts for a morph: the meta-skeleton clip planted over its two sources' contacts.

A morph (``morphplayer transition``) has no retarget to follow: each figure
plays its own clip, and through the window the blend of rotations and bone
lengths makes the feet slide.  :func:`plant_morph` plants the meta-skeleton
clip's feet over the frames its sources' feet are down: each limb of A and
of B (:func:`.contacts.limb_chains`) whose hip, knee and ankle all have a
meta joint is a meta limb (a leg paired in the map is one meta limb fed by
both); an output frame takes A's contacts (at the A time it shows) while the
morph weight is under 1/2 and B's from there on, so a plant that spans the
switch stays one plant.  Contacts are taken inside the morph window only
(``window``): before it the clip is A's and after it B's, whose feet are
their own.  There the blend is A itself at the window's start and B at its
end, so the plants fade in over the window's first quarter and out over its
last (a weight on the plants and the pelvis drop): no frame outside the
window changes.  The planting itself is :func:`.foot_plant.plant_chains`
(anchors, blend weights, pelvis drop, two-bone IK) on the meta clip, whose
bone lengths change from frame to frame (the IK reads them per frame).

numpy only; the loops are over limbs.
"""
from __future__ import annotations

import numpy as np

from .contacts import ContactSettings, LimbChain, detect_contacts, effector_points, floor_height, limb_chains
from .fk import motion_fk
from .foot_plant import PlantResult, plant_chains
from .motion import Motion

__all__ = ["plant_morph"]


def _side_contacts(m: Motion, st: ContactSettings):
    """``(chains, contacts (F, E))`` of one source clip."""
    from .retarget import hip_height
    chains, _ = limb_chains(m.skeleton, m)
    pts = effector_points(chains)
    if not len(pts):
        return chains, np.zeros((m.num_frames, 0), bool)
    world = motion_fk(m)
    return chains, detect_contacts(world[1][:, pts], m.fps, floor_height(m, world), hip_height(m), st)


def plant_morph(motion: Motion, meta, ma: Motion, mb: Motion, a_time, b_time, weights, *,
                window: tuple | None = None, settings: ContactSettings | None = None) -> PlantResult:
    """``motion`` (the morph on ``meta``'s skeleton, F frames) planted (module doc).

    meta: the :class:`~.meta_skeleton.MetaSkeleton` (``node_of(s)``: the meta
    joint of each joint of side ``s``); ma, mb: A's and B's clips as the morph
    plays them; a_time, b_time: ``(F,)`` the clip times shown at each frame
    (NaN where a clip is not shown); weights: ``(F,)`` the morph weight;
    window: ``(first, last)`` frames of the morph window: contacts only there,
    faded in and out with it (module doc); None: every frame."""
    st = settings or ContactSettings()
    M = motion.skeleton
    F = motion.num_frames
    anc = M.ancestors()
    a_time, b_time, w = (np.asarray(x, np.float64).reshape(F) for x in (a_time, b_time, weights))
    chains, feeds = [], {}           # meta chains; key -> index
    cols = []                        # per meta chain: list of (side, source contacts of c, of tip)
    for s, m, times in ((0, ma, a_time), (1, mb, b_time)):
        node = meta.node_of(s)
        src_chains, con = _side_contacts(m, st)
        k = 0
        for ch in src_chains:
            kc, kt = k, (k + 1 if ch.tip >= 0 else -1)
            k += len(ch.points)
            a, b, c = (int(node[j]) for j in (ch.a, ch.b, ch.c))
            tip = int(node[ch.tip]) if ch.tip >= 0 else -1
            if min(a, b, c) < 0 or not (anc[a, b] and anc[b, c]) or (tip >= 0 and not anc[c, tip]):
                continue
            key = (a, b, c)
            if key not in feeds:
                feeds[key] = len(chains)
                chains.append(LimbChain(ch.cls, ch.side, a, b, c, tip, -1))
                cols.append([])
            cols[feeds[key]].append((s, times, con[:, kc], con[:, kt] if kt >= 0 else None, m.fps, m.num_frames))
    if not chains:
        return plant_chains(motion, [], np.zeros((F, 0), bool), 1.0, 0.0, settings=st)
    use_a = (w < 0.5) & np.isfinite(a_time)
    use_b = ~use_a & np.isfinite(b_time)
    strength = None
    if window is not None:
        f0, f1 = max(int(window[0]), 0), int(window[1])
        inside = np.zeros(F, bool)
        inside[f0:f1 + 1] = True
        use_a &= inside
        use_b &= inside
        # The blend is A itself at the window's start and B at its end: no slide
        # to undo there.  The plants fade in over the window's first quarter and
        # out over its last, so no frame outside it changes.
        u = (np.arange(F) - f0) / max(f1 - f0, 1)
        x = np.clip(np.minimum(u, 1.0 - u) / 0.25, 0.0, 1.0)
        strength = np.where(inside, x * x * (3.0 - 2.0 * x), 0.0)
    use = (use_a, use_b)
    contacts = np.zeros((F, len(effector_points(chains))), bool)
    k = 0
    for ch, feed in zip(chains, cols):
        kt = k + 1 if ch.tip >= 0 else -1
        for s, times, cc, ct, fps, n in feed:
            rows = np.nonzero(use[s])[0]
            frame = np.clip(np.rint(times[rows] * fps).astype(np.int64), 0, n - 1)
            contacts[rows, k] |= cc[frame]
            if ct is not None:
                if kt >= 0:
                    contacts[rows, kt] |= ct[frame]
                else:
                    contacts[rows, k] |= ct[frame]
        k += len(ch.points)
    from .retarget import hip_height
    # Hip height and floor of the frames planted (the window's): a player that
    # bakes the window alone plants it as the whole clip's export does.
    part = motion if window is None else motion.slice(f0, f1 + 1)
    return plant_chains(motion, chains, contacts, hip_height(part), floor_height(part), settings=st,
                        strength=strength)
