"""When the morph happens (paper 4): weight curves and the transition's timing.

Weight curves ``w(u)``, ``u`` in ``[0, 1]`` across the window (clamped
outside): ``"smoothstep"`` ``3u^2 - 2u^3`` and ``"cosine"``
``(1 - cos(pi u)) / 2`` ease in and out (``w'(0) = w'(1) = 0``);
``"linear"`` ``u`` does not.  All are monotone with ``w(0) = 0``, ``w(1) = 1``.

Timing (:class:`TransitionPlan`): the timeline plays A from its time 0; the
window opens on the timeline at A's time ``a_start`` (with B at ``b_start``)
and lasts ``length`` seconds; afterwards B plays on.  Without time warping
both clips run at rate 1 through the window.  With it (``periods = (PA,
PB)``, the two gait cycles, past the paper) their rates are locked so the
cycles stay in phase: with ``P(u) = lerp(PA, PB, w(u))`` the blended cycle,
A runs at ``PA / P`` and B at ``PB / P``: A at rate 1 when the window opens,
B at rate 1 when it closes, both advancing the same fraction of a cycle per
second, so steps line up when the two cadences differ.  The integrals are
tabulated once per plan (257 samples, trapezoid rule) and interpolated.

The blend itself is :mod:`.rig` (the package overview: :mod:`morphplayer.core.morph`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["CURVES", "EASING_CURVES", "weight", "weight_slope", "TransitionPlan"]

CURVES = ("smoothstep", "cosine", "linear")
EASING_CURVES = ("smoothstep", "cosine")


# ----------------------------------------------------------------- weight curves
def _check_curve(curve: str):
    if curve not in CURVES:
        raise ValueError(f"unknown weight curve {curve!r} (one of {', '.join(CURVES)})")


def weight(u, curve: str = "smoothstep"):
    """``w(u)`` for ``u`` (scalar or array), clamped to ``[0, 1]`` outside the window."""
    _check_curve(curve)
    if isinstance(u, float) or np.ndim(u) == 0:  # the float test first: a frame's scalar path
        u = min(max(float(u), 0.0), 1.0)
        if curve == "smoothstep":
            return u * u * (3.0 - 2.0 * u)
        if curve == "cosine":
            return 0.5 - 0.5 * math.cos(math.pi * u)
        return u
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    if curve == "smoothstep":
        return u * u * (3.0 - 2.0 * u)
    if curve == "cosine":
        return 0.5 - 0.5 * np.cos(np.pi * u)
    return u


def weight_slope(u, curve: str = "smoothstep"):
    """``dw/du`` (zero outside the window)."""
    _check_curve(curve)
    u = np.asarray(u, dtype=np.float64)
    inside = (u >= 0.0) & (u <= 1.0)
    if curve == "smoothstep":
        d = 6.0 * u * (1.0 - u)
    elif curve == "cosine":
        d = 0.5 * np.pi * np.sin(np.pi * u)
    else:
        d = np.ones_like(u)
    return np.where(inside, d, 0.0)


# ----------------------------------------------------------------- timing
@dataclass(frozen=True)
class TransitionPlan:
    """When the window is and which clip times it samples (see module docstring).

    a_start, b_start: A's and B's times (s) when the window opens;
    length: window length (s), > 0; curve: one of :data:`CURVES`;
    periods: ``(PA, PB)`` gait periods (s) for time warping, or None.
    The timeline's window is ``[a_start, a_start + length]``.
    """
    a_start: float
    b_start: float
    length: float
    curve: str = "smoothstep"
    periods: tuple | None = None
    _grid: tuple = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        _check_curve(self.curve)
        if not (np.isfinite(self.length) and self.length > 0):
            raise ValueError(f"window length must be a positive number of seconds, not {self.length!r}")
        for name in ("a_start", "b_start"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite")
        if self.periods is not None:
            pa, pb = (float(p) for p in self.periods)
            if not (pa > 0 and pb > 0 and np.isfinite(pa) and np.isfinite(pb)):
                raise ValueError(f"periods must be positive, not {self.periods!r}")
            u = np.linspace(0.0, self.length, 257)
            P = pa + (pb - pa) * weight(u / self.length, self.curve)
            ia = _cumtrapz(pa / P, u)
            ib = _cumtrapz(pb / P, u)
            object.__setattr__(self, "periods", (pa, pb))
            object.__setattr__(self, "_grid", (u, ia, ib))

    @property
    def start(self) -> float:
        return float(self.a_start)

    @property
    def end(self) -> float:
        return float(self.a_start + self.length)

    @property
    def a_end(self) -> float:
        return float(self.a_start + (self._grid[1][-1] if self._grid else self.length))

    @property
    def b_end(self) -> float:
        return float(self.b_start + (self._grid[2][-1] if self._grid else self.length))

    def times(self, t):
        """Timeline time(s) -> ``(a_time, b_time, w)`` (floats for a scalar, else arrays).

        Outside the window the clip not shown still gets a time (its own clock
        run on at rate 1), so a batch can be evaluated uniformly; callers report
        it as unused (``w`` tells which side is shown)."""
        a0, b0, L = self.a_start, self.b_start, self.length
        if isinstance(t, float) or np.ndim(t) == 0:  # the float test first: a frame's scalar path
            t = float(t)
            u = t - a0
            if u <= 0.0:
                return t, b0 + u, 0.0
            if u >= L:
                return self.a_end + (u - L), self.b_end + (u - L), 1.0
            w = weight(u / L, self.curve)
            if self._grid is None:
                return t, b0 + u, w
            g = self._grid
            return a0 + float(np.interp(u, g[0], g[1])), b0 + float(np.interp(u, g[0], g[2])), w
        t = np.asarray(t, dtype=np.float64)
        u = t - a0
        w = weight(u / L, self.curve)
        if self._grid is None:
            return t.copy(), b0 + u, w
        g = self._grid
        uc = np.clip(u, 0.0, L)
        extra = u - uc  # rate 1 outside the window
        return a0 + np.interp(uc, g[0], g[1]) + extra, b0 + np.interp(uc, g[0], g[2]) + extra, w


def _cumtrapz(y, x):
    out = np.zeros_like(y)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))
    return out
