"""Motion correspondence (paper 4.2, automatic where the paper is manual).

Which frame of A should blend into which frame of B?  The paper lets the user
pick; here a distance between a pose of A and a pose of B -- two different
skeletons -- is computed on the meta-skeleton, summed over the transition
window, and minimised (in the spirit of Kovar and Gleicher's point-cloud
distance; joint positions cannot be compared across skeletons, bone
*directions* after the initial pose alignment can).

Features of a pose (:func:`pose_features`), per side, at the analysis rate:

- for each pair of the meta-skeleton except its top pair (the hips): the unit
  world direction of the bone from its nearest paired ancestor's joint to its
  own (after alignment these coincide at rest; bones shorter than 1e-3 of the
  figure on either side carry no direction and are left out);
- the hips' velocity, in hip heights per second (each figure its own,
  :func:`.retarget.hip_height`), so a dog's stride compares with a man's;
  where the hip height is under 1e-3 of the figure's size (a body root at
  its lowest point: a fish, a rig whose root on the floor holds the body and
  its IK controls) the figure's rest height stands in (:func:`speed_unit`),
  as retargeting falls back on heights there;
- the hips' turning rate (radians per second).
Directions and velocity are expressed relative to the figure's heading (the
twist about +Y of the hips' rotation change from the common aligned rest), so
where a figure walks does not matter, only how.

Distance between pose ``i`` of A and pose ``j`` of B::

    d(i, j) = w_dir / nb * sum_bones |u_A - u_B|^2
            + w_vel * |v_A - v_B|^2 + w_turn * (r_A - r_B)^2

(``|u_A - u_B|^2 = 2 - 2 cos`` of the angle between the bones), with
:data:`DEFAULT_WEIGHTS` ``w_dir = 1``, ``w_vel = 0.1`` s^2 and ``w_turn = 0.1``
s^2: bone directions decide the phase, velocity and turning break ties
between phases that look alike (left vs right foot forward differ in the
bones, standing vs walking in velocity).  The features are scaled by the
square roots of the weights so the whole matrix is one matmul,
``|f_A|^2 + |f_B|^2 - 2 f_A f_B^T``.

Window cost (:func:`window_costs`): the mean of ``d(i + k, j + k)`` over the
``K`` analysis frames of the window (``K = round(L * rate) + 1``), computed for
all ``(i, j)`` at once from cumulative sums along the diagonals.

Only windows that fit are candidates.  On a clamped clip a start ``t`` fits
when ``t + e <= duration``, where ``e`` is the clip time the window covers
there (``length``, or under time warping the plan's warped span,
``TransitionPlan.b_end - b_start``): decided in seconds, not by rounding the
window to analysis frames (which let the last candidate run up to half an
analysis frame past the end).  On a looping clip every start of one cycle is
a candidate and its window wraps.  The cost itself is summed along the
unwarped diagonal (the warp only moves where a window ends).
:func:`find_matches` returns the local minima of the
window cost (``scipy.ndimage.minimum_filter`` over +-0.1 s), best first, with
their costs, and the cost of the paper's default (both first frames);
the best is never worse than that default, since it is a candidate too.

The analysis rate is A's frame rate, lowered where needed so neither clip
holds more than :data:`MAX_FRAMES` analysis frames (long clips stay cheap;
results are times, in seconds).

Time warping needs each clip's gait period: :func:`estimate_period` takes the
autocorrelation of its direction features and picks the first strong peak.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import minimum_filter

from .fk import fk
from .meta_skeleton import MetaSkeleton
from .motion import Motion
from .quat import qconj, qmul, qrot

__all__ = ["DEFAULT_WEIGHTS", "MAX_FRAMES", "FIT_TOL", "Match", "MatchResult", "WindowError", "pose_features",
           "distance_matrix", "window_costs", "speed_unit", "find_matches", "estimate_period", "analysis_rate", "feature_bones"]

DEFAULT_WEIGHTS = {"direction": 1.0, "velocity": 0.1, "turn": 0.1}
MAX_FRAMES = 1200
FIT_TOL = 1e-9     # seconds: a window may end this far past a clamped clip's end (float round-off)


class WindowError(ValueError):
    """The window does not fit a clamped clip; ``side`` is 0 (A) or 1 (B)."""

    def __init__(self, side: int, message: str):
        super().__init__(message)
        self.side = side


@dataclass(frozen=True)
class Match:
    """A candidate transition: A's and B's times (s) at the window start, and its cost."""
    a_time: float
    b_time: float
    cost: float


@dataclass
class MatchResult:
    """:func:`find_matches`' answer.

    matches: local minima, best first; first_frames_cost: the window cost of
    starting both clips at their first frame; rate: the analysis rate (frames
    per second); window: ``K``; costs: the window cost matrix ``(candidate
    starts of A, of B)``, start ``i`` at time ``i / rate``; distances: the
    per-frame distance matrix; durations, extents, loops: per clip its
    duration (s), the clip time (s) the window covers, whether it loops --
    what decides which starts fit (:meth:`fits`, :meth:`latest_start`).
    """
    matches: list
    first_frames_cost: float | None
    rate: float
    window: int
    costs: np.ndarray
    distances: np.ndarray
    durations: tuple = (float("inf"), float("inf"))
    extents: tuple = (0.0, 0.0)
    loops: tuple = (False, False)

    @property
    def best(self) -> Match:
        return self.matches[0]

    def latest_start(self, side: int) -> float:
        """The latest start (s) on clip ``side`` whose window fits: ``duration -
        extent`` on a clamped clip, ``inf`` on a looping one (it wraps)."""
        if self.loops[side]:
            return float("inf")
        return float(self.durations[side] - self.extents[side])

    def fits(self, a_time: float, b_time: float) -> bool:
        """Whether a window opening at these clip times stays inside both clips."""
        return all(0.0 <= t <= self.latest_start(s) + FIT_TOL or (self.loops[s] and t >= 0.0)
                   for s, t in enumerate((a_time, b_time)))

    def clamp(self, a_time: float, b_time: float) -> tuple:
        """The nearest start times that fit (each clamped into ``[0, latest_start]``)."""
        return tuple(float(min(max(t, 0.0), self.latest_start(s))) for s, t in enumerate((a_time, b_time)))

    def clamp_frames(self, a_frame: float, b_frame: float, fps_a: float, fps_b: float) -> tuple:
        """Start frames (frame ``f`` of a clip at ``fps`` opens at ``f / fps``) moved
        to the nearest that fit: each into ``[0, last]``, ``last`` the latest whole
        frame whose window ends inside a clamped clip (a looping clip's are kept)."""
        out = []
        for s, (f, fps) in enumerate(((a_frame, fps_a), (b_frame, fps_b))):
            f = max(float(f), 0.0)
            last = self.latest_start(s)
            if np.isfinite(last):
                k = float(np.floor(last * fps + 1e-6))
                if k / fps > last + FIT_TOL:       # the 1e-6 frame of slack let one too many in
                    k -= 1.0
                f = min(f, max(k, 0.0))
            out.append(f)
        return tuple(out)

    def cost_at(self, a_time: float, b_time: float) -> float:
        """Window cost of starting at these times (nearest analysis frames);
        ``inf`` where the window does not fit."""
        if not self.fits(a_time, b_time):
            return float("inf")
        i = int(round(a_time * self.rate))
        j = int(round(b_time * self.rate))
        i = i % self.costs.shape[0] if self.loops[0] else min(i, self.costs.shape[0] - 1)
        j = j % self.costs.shape[1] if self.loops[1] else min(j, self.costs.shape[1] - 1)
        return float(self.costs[i, j])


def feature_bones(meta: MetaSkeleton) -> np.ndarray:
    """``(nb, 2)`` meta joints ``(anchor, joint)`` of the bones compared: each pair
    but the top one, from its nearest paired ancestor, where that bone has a
    length on both sides (see module docstring)."""
    out = []
    kinds = meta.kind
    par = meta.parents
    rest, tol = [], []
    for s in range(2):
        skel = meta.side_skeleton(s)
        rest.append(skel.rest_world()[1])
        tol.append(1e-3 * skel.size())   # once per side, not per bone
    for m in range(meta.num_joints):
        if kinds[m] != "pair" or m == meta.top:
            continue
        p = par[m]
        while p >= 0 and kinds[p] != "pair":
            p = par[p]
        if p < 0:
            continue
        ok = True
        for s in range(2):
            a, b = meta.joint[s, p], meta.joint[s, m]
            if np.linalg.norm(rest[s][b] - rest[s][a]) < tol[s]:
                ok = False
        if ok:
            out.append((p, m))
    return np.array(out, np.int64).reshape(-1, 2)


def analysis_rate(motion_a: Motion, spans) -> float:
    """A's frame rate, lowered so no clip span (seconds) exceeds :data:`MAX_FRAMES` frames."""
    rate = float(motion_a.fps)
    for span in spans:
        if span > 0:
            rate = min(rate, (MAX_FRAMES - 1) / span)
    return rate


def speed_unit(motion: Motion) -> float:
    """The length the hips' velocity is measured in: the hip height
    (:func:`.retarget.hip_height`), or the rest height where that is under
    1e-3 of the figure's size (module docstring)."""
    from .retarget import hip_height
    h = hip_height(motion)
    size = motion.skeleton.size()
    return h if h >= 1e-3 * size else max(motion.skeleton.height(), 1e-3 * size, 1e-12)


def pose_features(meta: MetaSkeleton, side: int, motion: Motion, times: np.ndarray,
                  loop: bool = False, weights: dict | None = None, hip_h: float | None = None) -> np.ndarray:
    """Weighted features ``(len(times), 3 nb + 4)`` of ``motion`` (side ``side`` of
    ``meta``) sampled at ``times`` (see module docstring)."""
    wts = dict(DEFAULT_WEIGHTS, **(weights or {}))
    times = np.asarray(times, np.float64)
    skel = motion.skeleton
    lr, rp, lp = motion.sample(times, "loop" if loop else "clamp")
    if loop and motion.num_frames > 1:
        cyc = np.floor(times * motion.fps / (motion.num_frames - 1))
        rp = rp + cyc[:, None] * (motion.root_pos[-1] - motion.root_pos[0]) * (1.0, 0.0, 1.0)
    wr, wp = fk(skel, lr, rp, lp)
    bones = feature_bones(meta)
    ja = meta.joint[side, bones[:, 0]]
    jb = meta.joint[side, bones[:, 1]]
    top = meta.joint[side, meta.top]
    # heading: twist about +Y of the hips' world rotation change from the common rest
    rest_w = meta.q[side, meta.top]  # G = W q, so the change is W q inv(G_rest)
    delta = qmul(qmul(wr[:, top], rest_w[None]), qconj(meta.rest_world_rot[meta.top])[None])
    psi = 2.0 * np.arctan2(delta[:, 2], delta[:, 0])
    c, s = np.cos(-psi / 2.0), np.sin(-psi / 2.0)
    unyaw = np.stack([c, np.zeros_like(c), s, np.zeros_like(c)], axis=-1)  # rotation by -psi about +Y
    d = wp[:, jb] - wp[:, ja]
    d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    d = qrot(unyaw[:, None], d)
    if hip_h is None:
        hip_h = speed_unit(motion)
    dt = np.gradient(times) if times.shape[0] > 1 else np.ones(1)
    hips = wp[:, top]
    vel = (np.gradient(hips, axis=0) if times.shape[0] > 1 else np.zeros_like(hips)) / dt[:, None]
    vel = qrot(unyaw, vel) / max(hip_h, 1e-9)
    psi_u = np.unwrap(psi)
    turn = (np.gradient(psi_u) if times.shape[0] > 1 else np.zeros(1)) / dt
    nb = max(bones.shape[0], 1)
    return np.concatenate([d.reshape(len(times), -1) * np.sqrt(wts["direction"] / nb),
                           vel * np.sqrt(wts["velocity"]), turn[:, None] * np.sqrt(wts["turn"])], axis=1)


def distance_matrix(fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """``D (Fa, Fb)``: squared distances between feature rows, one matmul."""
    d = (np.einsum("ik,ik->i", fa, fa)[:, None] + np.einsum("jk,jk->j", fb, fb)[None, :] - 2.0 * fa @ fb.T)
    return np.maximum(d, 0.0)


def window_costs(D: np.ndarray, K: int, n_a: int, n_b: int) -> np.ndarray:
    """``C (n_a, n_b)``: ``mean_k D[i + k, j + k]`` for ``k < K``; ``D`` must hold
    at least ``n_a + K - 1`` rows and ``n_b + K - 1`` columns.

    Prefix sums along the diagonals, ``P[i, j] = D[i, j] + P[i - 1, j - 1]``,
    built one row (or column) of the *shorter* side at a time, so a
    2752-frame clip against a 344-frame one takes ~100 contiguous vector adds;
    each window is then the difference of two prefix sums.  (The previous
    skew-and-cumsum version gathered a ``(Fa, Fa + Fb - 1)`` array and took
    ~100 ms there, dragged on every change of the window length.)"""
    Fa, Fb = D.shape
    if n_a + K - 1 > Fa or n_b + K - 1 > Fb or K < 1:
        raise ValueError("distance matrix too small for the window")
    flip = Fb < Fa                   # walk the shorter side (diagonals are symmetric in i, j)
    X = np.ascontiguousarray(D.T) if flip else np.asarray(D, np.float64)
    P = np.zeros((X.shape[0] + 1, X.shape[1] + 1))  # P[r + 1, c + 1]: prefix sum ending at X[r, c]
    for r in range(X.shape[0]):
        np.add(X[r], P[r, :-1], out=P[r + 1, 1:])
    if flip:
        P = P.T
    return (P[K:K + n_a, K:K + n_b] - P[:n_a, :n_b]) / K


def find_matches(meta: MetaSkeleton, motion_a: Motion, motion_b: Motion, length: float,
                 loops=(False, False), weights: dict | None = None, top: int = 8,
                 extents=None) -> MatchResult:
    """Ranked transition candidates for a window of ``length`` seconds (module docstring).

    extents: ``(eA, eB)`` the clip time (s) the window covers in A and in B
    (default ``(length, length)``; time warping changes them).  Every
    candidate start fits: ``start + extent <= duration`` on a clamped clip.
    Raises :class:`WindowError` (a ValueError) when no window fits a clamped clip."""
    la, lb = (bool(x) for x in loops)
    length = float(length)
    ext = (length, length) if extents is None else tuple(float(e) for e in extents)
    dur = (float(motion_a.duration), float(motion_b.duration))
    for s, (d, e, lp) in enumerate(zip(dur, ext, (la, lb))):
        if not lp and e > d + FIT_TOL:
            warped = f", {e:.3f} s of {'AB'[s]} with time warp" if abs(e - length) > FIT_TOL else ""
            raise WindowError(s, f"the window ({length:g} s{warped}) is longer than {'AB'[s]} ({d:g} s)")
    # spans sampled: a clamped clip up to its last start plus the window, a looping one a cycle more
    spans = [d + length if lp else max(d, d - e + length) for d, e, lp in zip(dur, ext, (la, lb))]
    rate = analysis_rate(motion_a, spans)
    K = int(round(length * rate)) + 1
    # candidate starts i / rate: a clamped clip's whose window fits (in seconds), a looping clip's over one cycle
    n = []
    for d, e, lp in zip(dur, ext, (la, lb)):
        if lp:
            n.append(max(int(np.floor(d * rate + 1e-9)), 1))
        else:
            n.append(int(np.floor((d - e + FIT_TOL) * rate)) + 1)
    n_a, n_b = n
    ta = np.arange(n_a + K - 1) / rate
    tb = np.arange(n_b + K - 1) / rate
    fa = pose_features(meta, 0, motion_a, ta, la, weights, speed_unit(motion_a))
    fb = pose_features(meta, 1, motion_b, tb, lb, weights, speed_unit(motion_b))
    D = distance_matrix(fa, fb)
    C = window_costs(D, K, n_a, n_b)
    radius = max(1, int(round(0.1 * rate)))
    mode = ("wrap" if la else "nearest", "wrap" if lb else "nearest")
    filt = minimum_filter(C, size=2 * radius + 1, mode=mode)
    cand = np.argwhere(C <= filt)
    costs = C[cand[:, 0], cand[:, 1]]
    order = np.argsort(costs, kind="stable")
    matches, seen = [], []
    for k in order:
        i, j = (int(x) for x in cand[k])
        if any(abs(i - a) <= radius and abs(j - b) <= radius for a, b in seen):
            continue  # a plateau of equal minima: keep one
        seen.append((i, j))
        matches.append(Match(i / rate, j / rate, float(C[i, j])))
        if len(matches) >= top:
            break
    return MatchResult(matches, float(C[0, 0]), rate, K, C, D, dur, ext, (la, lb))


def estimate_period(meta: MetaSkeleton, side: int, motion: Motion, loop: bool = False,
                    min_s: float = 0.3, max_s: float = 3.0) -> float | None:
    """Gait period (s) of ``motion`` from the autocorrelation of its bone-direction
    features: the first local maximum above 0.5 whose value is within 80% of
    the best in ``[min_s, max_s]``; None if the clip shows no cycle there.  A
    looping clip is analysed over three cycles."""
    span = motion.duration * (3.0 if loop else 1.0)
    rate = min(float(motion.fps), 60.0)
    n = int(np.floor(span * rate)) + 1
    if n < 8:
        return None
    t = np.arange(n) / rate
    f = pose_features(meta, side, motion, t, loop, {"direction": 1.0, "velocity": 0.0, "turn": 0.0}, 1.0)
    f = f - f.mean(axis=0)
    var = np.einsum("ik,ik->", f, f) / n
    if var <= 1e-12:
        return None
    kmin = max(1, int(np.ceil(min_s * rate)))
    kmax = min(int(np.floor(max_s * rate)), n - max(4, n // 4))
    if kmax <= kmin:
        return None
    spec = np.fft.rfft(f, n=2 * n, axis=0)
    ac = np.fft.irfft(np.sum(np.abs(spec) ** 2, axis=1), n=2 * n)[:n]
    r = ac / (var * (n - np.arange(n)))
    seg = r[kmin:kmax + 1]
    peaks = [k for k in range(1, len(seg) - 1) if seg[k] >= seg[k - 1] and seg[k] >= seg[k + 1] and seg[k] > 0.5]
    if not peaks:
        return None
    best = max(seg[k] for k in peaks)
    k = next(k for k in peaks if seg[k] >= 0.8 * best)
    # parabolic refinement of the peak
    y0, y1, y2 = seg[k - 1], seg[k], seg[k + 1]
    den = y0 - 2 * y1 + y2
    off = 0.5 * (y0 - y2) / den if den != 0 else 0.0
    return float((kmin + k + off) / rate)
