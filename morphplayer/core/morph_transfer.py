"""Carry a clip's morph-target weights onto another mesh's targets (retarget).

A source clip that animates its mesh's blend shapes (``Motion.morph_weights``
``(F, Ts)``, in the source mesh's target order) gives the retargeted clip
weights ``(F, Tt)`` for the target mesh's targets:

- **by name** where any target name (glTF ``mesh.extras.targetNames``) is
  also a source target name: each such target takes that source column;
  the target's other targets keep their default weights (said in the note);
- else **by index** where both meshes have the same number of targets
  (target ``k`` takes source column ``k``; said in the note, and warned
  where both meshes name their targets and no name agrees, since an order
  is a convention, not a fact);
- else nothing is carried, and the warning says why.

Generated names (``"<node>:<k>"``, a mesh without ``targetNames``) never
match by name.  Returns plain arrays and one-line texts; the caller decides
how to say them (``io.retarget_run`` notes and warns).
"""
from __future__ import annotations

import re

import numpy as np

__all__ = ["carry_weights", "Carried"]

_GENERATED = re.compile(r"^\d+:\d+$")


class Carried:
    """``weights (F, Tt)`` float64 or None; ``note``: how they were matched
    (or None); ``warning``: why nothing / not everything was carried (or None)."""
    __slots__ = ("weights", "note", "warning")

    def __init__(self, weights, note=None, warning=None):
        self.weights, self.note, self.warning = weights, note, warning


def _real(names) -> list:
    return [n for n in names if not _GENERATED.match(str(n))]


def _few(names, k: int = 4) -> str:
    names = list(names)
    return ", ".join(repr(n) for n in names[:k]) + (f" and {len(names) - k} more" if len(names) > k else "")


def carry_weights(src_names, src_weights, tgt_morph) -> Carried:
    """Weights of the target's targets from a source clip's (module docstring).

    src_names: the source mesh's ``Ts`` target names; src_weights: ``(F, Ts)``
    or None (the clip animates none: nothing to carry, no warning); tgt_morph:
    the target mesh's :class:`~.morph_targets.MorphTargets` or None."""
    if src_weights is None:
        return Carried(None)
    w = np.asarray(src_weights, np.float64)
    F, Ts = w.shape
    if tgt_morph is None or tgt_morph.count == 0:
        return Carried(None, warning=f"the source clip animates {Ts} morph target{'s' * (Ts != 1)} "
                                     "but the target mesh has none: weights not carried")
    Tt = tgt_morph.count
    tnames, snames = list(tgt_morph.names), list(src_names)
    col = {n: k for k, n in enumerate(snames) if not _GENERATED.match(str(n))}
    hits = [(t, col[n]) for t, n in enumerate(tnames) if n in col]
    if hits:
        out = np.broadcast_to(np.asarray(tgt_morph.default, np.float64), (F, Tt)).copy()
        t_idx, s_idx = (np.array(x) for x in zip(*hits))
        out[:, t_idx] = w[:, s_idx]
        note = f"morph weights carried by name ({len(hits)} of {Tt} target{'s' * (Tt != 1)})"
        missing = [tnames[t] for t in range(Tt) if t not in set(t_idx.tolist())]
        unused = [snames[s] for s in range(Ts) if s not in set(s_idx.tolist())]
        warning = None
        if missing or unused:
            parts = []
            if missing:
                parts.append(f"target {_few(missing)} not in the source (default weights)")
            if unused:
                parts.append(f"source {_few(unused)} not on the target (dropped)")
            warning = "morph targets by name: " + "; ".join(parts)
        return Carried(out, note, warning)
    if Ts == Tt:
        note = f"morph weights carried by index ({Tt} targets, no names in common)"
        if _real(tnames) and _real(snames):   # both named, differently: the order may not agree
            return Carried(w.copy(), note, f"morph target names differ ({_few(snames, 2)} vs {_few(tnames, 2)}): "
                                           f"weights carried by index")
        return Carried(w.copy(), note)
    why = "no names in common" if _real(tnames) and _real(snames) else "no target names to match"
    return Carried(None, warning=f"the source clip animates {Ts} morph targets, the target mesh has {Tt} and "
                                 f"{why}: weights not carried (the target shows its defaults)")
