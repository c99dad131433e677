"""A scene character that plays another clip retargeted onto its skeleton.

The scene key ``retarget`` (:mod:`morphplayer.io.scene`): ``{"from": CLIP,
"map": MAP}``.  :func:`retarget_onto` does what ``morphplayer retarget CLIP
--onto TARGET --map MAP`` does, in the canonical frame (Y up, metres) the
scene is drawn in: both sides converted, the map bound in whichever
direction it was written (columns [source, target] or [target, source]),
the map's alignment poses (else the target character's ``align_pose``,
else the rest poses), the transfer and the joint limits the command applies
by default: it runs :func:`~morphplayer.io.retarget_run.retarget_loaded`,
the command's own code, so a scene shows exactly what the command writes,
before the command's return to the target's own units.  Morph targets too:
where the clip animates its mesh's targets, their weights are carried onto
the target character's mesh (``target_mesh``) as the command carries them
(:func:`~morphplayer.io.retarget_run.mesh_morph_pair`), so the player plays
them; a mismatch is the command's one warning line.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import InputError

__all__ = ["retarget_onto"]


def retarget_onto(target, clip_spec: str, map_path, where, align_pose=None, target_mesh=None):
    """``clip_spec``'s motion retargeted onto ``target`` (a canonical
    :class:`~morphplayer.core.motion.Motion`, whose skeleton is used) through
    the map at ``map_path``: a Motion on ``target.skeleton`` with the clip's
    frames and fps.  ``where`` names the scene in errors; InputError (one
    line) for a clip or map that does not fit.  ``target_mesh``: the
    character's mesh (its morph targets take the clip's weights), or None."""
    from ..core.correspondence import MappingError
    from .load import load_placed
    from .mapfile import read_mapfile
    from .retarget_run import mesh_morph_pair, retarget_loaded, target_limits_for

    src, src_asset, _ = load_placed(clip_spec)
    mapping = read_mapfile(map_path)
    limits = target_limits_for(map_path, target, None, None)  # from the character's own clip
    try:
        done = retarget_loaded(src, target, None, mapping, (None, align_pose), (clip_spec, where),
                               map_name=str(map_path), limits=limits,
                               morph=mesh_morph_pair(getattr(src_asset, "mesh", None), target_mesh))
    except MappingError as e:
        raise InputError(e.path or map_path, f"{e.message} (retarget in {Path(where).name})", e.line) from None
    return done.canonical
