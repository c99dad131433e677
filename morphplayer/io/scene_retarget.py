"""A scene character that plays another clip retargeted onto its skeleton.

The scene key ``retarget`` (:mod:`morphplayer.io.scene`): ``{"from": CLIP,
"map": MAP}``.  :func:`retarget_onto` does what ``morphplayer retarget CLIP
--onto TARGET --map MAP`` does, in the canonical frame (Y up, metres) the
scene is drawn in: both sides converted, the map bound in whichever
direction it was written (columns [source, target] or [target, source]),
the map's alignment poses (else the target character's ``align_pose``,
else the rest poses), and the whole clip through
:func:`~morphplayer.core.retarget.build_retargeter` -- so a scene shows
exactly what the command writes, before the command's return to the
target's own units.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["retarget_onto"]


def retarget_onto(target, clip_spec: str, map_path, where, align_pose=None):
    """``clip_spec``'s motion retargeted onto ``target`` (a canonical
    :class:`~morphplayer.core.motion.Motion`, whose skeleton is used) through
    the map at ``map_path``: a Motion on ``target.skeleton`` with the clip's
    frames and fps.  ``where`` names the scene in errors; InputError (one
    line) for a clip or map that does not fit."""
    from ..core.correspondence import MappingError, bind_either_way, bind_mapping
    from ..core.motion import Motion
    from ..core.pose_choice import choose_align_pose
    from ..core.retarget import build_retargeter
    from .load import load_placed, split_spec
    from .mapfile import read_mapfile

    src, _, _ = load_placed(clip_spec)
    if not (np.all(np.isfinite(src.local_rot)) and np.all(np.isfinite(src.root_pos))):
        raise InputError(split_spec(clip_spec)[0], "motion holds NaN or infinite values")
    mapping = read_mapfile(map_path)
    try:
        bound, side = bind_either_way(mapping, src.skeleton, target.skeleton, flip="map")
    except MappingError as e:
        raise InputError(e.path or map_path, f"{e.message} (retarget in {Path(where).name})", e.line) from None
    mapping = bound.mapping
    from_map = dict(mapping.align_pose or {})
    posed = []
    for m, setting in ((src, from_map.get("source", "rest")),
                       (target, align_pose if align_pose is not None else from_map.get("target", "rest"))):
        try:
            posed.append(choose_align_pose(m, setting)[0])
        except ValueError as e:
            raise InputError(where, f"retarget: align pose: {e}") from None
    if posed[0] is not src or posed[1] is not target:
        bound = bind_mapping(mapping, posed[0].skeleton, posed[1].skeleton)
    src = posed[0]
    r = build_retargeter(bound, src)
    lr, rp, lp = r.pose(src.local_rot, src.root_pos, src.local_pos)
    return Motion(posed[1].skeleton, src.fps, lr, rp, lp, src.name)
