"""Retarget a loaded clip onto a loaded character, as ``morphplayer retarget``
does: the one implementation behind the command, ``morphplayer batch`` and a
scene's ``retarget`` key (:mod:`.scene_retarget`), so all three give the
same frames.

Steps (inputs in the canonical frame, Y up, metres, from
:func:`~morphplayer.io.load.load_placed`): the map bound in whichever column
order binds (:func:`~morphplayer.core.correspondence.bind_either_way`), the
alignment poses (the caller's, else the map's, else the rest poses), the
transfer (:func:`~morphplayer.core.retarget.build_retargeter`, chunked with
progress on long clips), then the post-transfer steps on the output, in
order: joint limits (:mod:`morphplayer.core.joint_limits`), foot contacts
(:mod:`morphplayer.core.foot_plant`).  Bad input raises
:class:`~morphplayer.errors.InputError` naming the file.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CHUNK", "Retargeted", "retarget_loaded", "target_limits_for", "morph_pair", "mesh_morph_pair",
           "target_slots"]

CHUNK = 100_000  # frames per progress step; chunks are exact (constants come from the whole clip)


@dataclass(frozen=True)
class Retargeted:
    """What :func:`retarget_loaded` returns: ``motion`` in TARGET's own frame
    (units, axes, offsets: what OUT holds), ``canonical`` the same in Y up,
    metres on the canonical target skeleton (for drawing), the retargeter
    (``scale``), and notes on the alignment poses chosen."""
    motion: object
    canonical: object
    retargeter: object
    notes: list
    limits_report: object = None  # :class:`~morphplayer.core.joint_limits.LimitReport` or None


def retarget_loaded(src, tgt, tgt_place, mapping, aligns, specs, say=None, map_name=None,
                    limits=None, contacts: bool = True, contact_only=None, morph=None) -> Retargeted:
    """Retarget loaded motion ``src`` onto loaded ``tgt`` (both Y up, metres,
    from :func:`~morphplayer.io.load.load_placed`; ``tgt_place`` its placement)
    through ``mapping`` (a :class:`~morphplayer.core.correspondence.Mapping`,
    either column order).  ``aligns``: the two ``--align-pose`` settings (None:
    the map's, else rest); ``specs``: the two input specs, for messages;
    ``say(msg)``: progress; ``limits``: the target's joint limits
    (:func:`target_limits_for`) applied after the transfer, or None for the
    pure transfer; ``contacts``: plant the target's effectors over the
    source's foot contacts (:func:`~morphplayer.core.foot_plant.plant_contacts`;
    ``contact_only``: the source joints to use, default every effector);
    ``morph``: ``(source mesh's target names, target mesh's MorphTargets or
    None)`` to carry the source clip's morph weights onto the target's
    targets (:func:`~morphplayer.core.morph_transfer.carry_weights`; a
    mismatch is a warning, never an error), None: not carried.
    Bad input raises InputError naming the file."""
    import numpy as np

    from ..core.correspondence import bind_either_way, bind_mapping
    from ..core.motion import Motion
    from ..core.pose_choice import choose_align_pose
    from ..core.retarget import build_retargeter
    from ..core.units import from_canonical
    from ..errors import InputError
    from .load import split_spec

    say = say or (lambda msg: None)
    if not (np.all(np.isfinite(src.local_rot)) and np.all(np.isfinite(src.root_pos))):
        raise InputError(split_spec(specs[0])[0], "motion holds NaN or infinite values")
    notes = []
    # A map written the other way round ([target, source]) that binds once
    # reversed says unambiguously which joints correspond: use it reversed,
    # and say so.  A map bad both ways keeps its own error.
    bound, side = bind_either_way(mapping, src.skeleton, tgt.skeleton, flip="map")
    if side == "target":
        mapping = bound.mapping
        say(f"{map_name or 'the map'}: the map's columns are [target, source]; using it reversed")
    # Alignment poses: the command line's, else the map's, else the rest poses.
    from_map = dict(mapping.align_pose or {})
    posed = []
    for m, setting, role, spec in ((src, aligns[0], "source", specs[0]), (tgt, aligns[1], "target", specs[1])):
        setting = setting if setting is not None else from_map.get(role, "rest")
        try:
            m2, frame, note = choose_align_pose(m, setting)
        except ValueError as e:
            raise InputError(split_spec(spec)[0], f"--align-pose: {e}") from None
        if frame is not None:
            notes.append(f"{role} {split_spec(spec)[0].name} aligns on {note}")
        posed.append(m2)
    if posed[0] is not src or posed[1] is not tgt:
        src, tgt = posed
        bound = bind_mapping(mapping, src.skeleton, tgt.skeleton)  # same names: binds as before
    F = src.num_frames
    r = build_retargeter(bound, src)
    if F > CHUNK:
        parts = []
        for a in range(0, F, CHUNK):
            b = min(F, a + CHUNK)
            parts.append(r.pose(src.local_rot[a:b], src.root_pos[a:b],
                                None if src.local_pos is None else src.local_pos[a:b]))
            say(f"retarget: {b}/{F} frames ({100 * b // F}%)")
        lr, rp = (np.concatenate([p[k] for p in parts]) for k in (0, 1))
        lp = None if parts[0][2] is None else np.concatenate([p[2] for p in parts])
    else:
        lr, rp, lp = r.pose(src.local_rot, src.root_pos, src.local_pos)
    report = None
    if limits is not None:  # transfer -> limits (-> contacts): steps on the output
        lr, report = limits.apply(tgt.skeleton, lr)
    canonical = Motion(tgt.skeleton, src.fps, lr, rp, lp, src.name)
    if contacts:
        canonical, note = _plant(canonical, src, bound, r, contact_only)
        if note:
            notes.append(note)
    if morph is not None:
        canonical = _carry_morph(canonical, src, morph, notes)
    # Back into TARGET's own frame and skeleton: its units, axes, offsets, rest
    # pose (``tgt_place`` None: the caller draws the canonical motion).
    out = canonical if tgt_place is None else from_canonical(canonical, tgt_place)
    return Retargeted(out, canonical, r, notes, report)


def morph_pair(src_asset, tgt_asset):
    """``(source mesh's target names, target mesh's MorphTargets or None)``
    for :func:`~morphplayer.io.retarget_run.retarget_loaded`'s ``morph``
    (the source clip's weights are carried onto the target's targets)."""
    return mesh_morph_pair(getattr(src_asset, "mesh", None), getattr(tgt_asset, "mesh", None))


def mesh_morph_pair(src_mesh, tgt_mesh):
    """:func:`morph_pair` from the two meshes themselves (either None): a
    scene's target mesh may come from another file than its motion."""
    sm = getattr(src_mesh, "morph", None)
    return (() if sm is None else sm.names), getattr(tgt_mesh, "morph", None)


def target_slots(asset):
    """The target mesh's morph slots (``{node: (first, count)}``) or None."""
    m = getattr(getattr(asset, "mesh", None), "morph", None)
    return None if m is None else m.slots


def _carry_morph(motion, src, morph, notes):
    """``motion`` with the source clip's morph weights on the target's
    targets (frame for frame: the transfer keeps the source's frames)."""
    import warnings
    from dataclasses import replace

    from ..core.morph_transfer import carry_weights
    got = carry_weights(morph[0], src.morph_weights, morph[1])
    if got.warning:
        warnings.warn(got.warning, stacklevel=3)
    if got.note:
        notes.append(got.note)
    if got.weights is None or got.weights.shape[0] != motion.num_frames:
        return motion
    return replace(motion, morph_weights=got.weights)


def _plant(motion, src, bound, r, only):
    """The contacts step (module doc): ``(motion, note or None)``."""
    import numpy as np

    from ..core.foot_plant import plant_contacts
    res = plant_contacts(motion, src, bound, hips=(r.h_source, r.h_target), floor=r.ground, only=only)
    planted = res.target_contacts.any(axis=0)
    if not planted.any():
        return res.motion, None
    frames = float(res.target_contacts.any(axis=1).mean())
    n = int(planted.sum())
    return res.motion, (f"{n} effector{'s' if n != 1 else ''} planted over {100 * frames:.0f}% of frames"
                        + (f", pelvis lowered up to {np.max(res.drop) / max(res.target_hip, 1e-12):.1%} "
                           f"of its height" if res.drop.any() else ""))


def target_limits_for(map_path, tgt, asset, place, scope: str = "hinges"):
    """TARGET's joint limits (canonical frame, on ``tgt``'s skeleton) or None:
    derived from its own clips (``scope``: which joints,
    :data:`~morphplayer.core.joint_limits_derive.SCOPES`; by default the
    knees and elbows), the map's ``limits`` replacing theirs (``map_path``
    None: a suggested map, no ``limits`` entry)."""
    from ..core.joint_limits_derive import target_limits
    from ..core.units import to_canonical
    from ..errors import InputError
    from .map_limits import limit_lines, read_map_limits
    spec = read_map_limits(map_path) if map_path is not None else {}
    clips = [tgt.local_rot]
    if asset is not None:  # a glTF: every animation it has (the chosen one is among them)
        clips = [to_canonical(m, place).local_rot for m in asset.animations.values()] or clips
    try:
        return target_limits(tgt.skeleton, clips, spec, scope=scope)
    except ValueError as e:
        missing = next((n for n in spec if n not in tgt.skeleton.index), None)
        line = limit_lines(map_path).get(missing) if missing and map_path is not None else None
        raise InputError(map_path or "<map>", str(e), line) from None
