"""The morph's transition settings (:class:`TransitionSettings`): where the
window opens, how long it lasts, the weight curve, time warping, the blend;
checked on construction (ValueError), so a Session never holds a bad one."""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.inertialize import BLENDS
from ..core.morph.plan import CURVES
from ..io.scene import parse_at


@dataclass(frozen=True)
class TransitionSettings:
    """Where and how the morph happens.

    at: ``"auto"`` (best match, :mod:`morphplayer.core.motion_match`) or
        ``(a_frame, b_frame)`` frame indices of the two clips (numbers; may be
        fractional) where the window opens;
    length: window length, seconds; curve: weight curve (:data:`CURVES`);
    time_warp: lock the two gait cycles through the window (past the paper);
    blend: ``"crossfade"`` (the paper's: both clips blended by ``w``) or
    ``"inertialize"`` (switch to B as the window opens and decay the offset,
    :mod:`morphplayer.core.inertialize`; ``curve`` is then unused).
    """
    at: object = "auto"
    length: float = 1.5
    curve: str = "smoothstep"
    time_warp: bool = False
    blend: str = "crossfade"

    def __post_init__(self):
        at = self.at
        if isinstance(at, str):
            if at != "auto":
                at = parse_at(at)
        else:
            try:
                fa, fb = at
                at = (float(fa), float(fb))
            except (TypeError, ValueError):
                raise ValueError(f"at must be 'auto' or (a_frame, b_frame), not {self.at!r}") from None
            if not all(math.isfinite(x) for x in at):
                raise ValueError(f"at frames must be finite, not {self.at!r}")
        object.__setattr__(self, "at", at)
        if not (isinstance(self.length, (int, float)) and math.isfinite(self.length) and self.length > 0):
            raise ValueError(f"length must be a positive number of seconds, not {self.length!r}")
        object.__setattr__(self, "length", float(self.length))
        if self.curve not in CURVES:
            raise ValueError(f"unknown curve {self.curve!r} (one of {', '.join(CURVES)})")
        object.__setattr__(self, "time_warp", bool(self.time_warp))
        if self.blend not in BLENDS:
            raise ValueError(f"unknown blend {self.blend!r} (one of {', '.join(BLENDS)})")
