"""Joint limits from a character's own clips, or from a map file's ``limits``.

:func:`derive_limits` reads the ranges of :class:`~.joint_limits.JointLimits`
from sample poses (a character's animations and its rest pose): ``ref`` is
their quaternion mean; the swing centre and the ellipse's axes the principal
axes of the bone directions about the middle of their extent (not their mean:
a knee's clips sit mostly near straight, and an ellipse about their mean
would let it bend backwards); the semi-axes those of the ellipse of least
``a + b`` on those axes that holds every sample; the twist range the extent
of the samples' twists about their circular mean.  A joint whose samples
reach past what a cone can bound (``angle + margin >= pi``) has no swing
limit, one whose twist spans a full turn no twist limit.

:func:`limits_from_spec` makes limits from a map file's ``limits`` entry
(:mod:`morphplayer.io.map_limits`); :func:`target_limits` is what the
commands use: derived from a target's clips that move, the map's joints
replacing theirs.  Angles in radians (the map file's in degrees).
"""
from __future__ import annotations

import math

import numpy as np

from .joint_limits import ARRAY_FIELDS, DEFAULT_MARGIN, JointLimits, ellipse_norm, measure_parts, bone_axes, dot2, dot4
from .quat import cross3, dot3, qconj, qmul, qnormalize, qrot3

__all__ = ["derive_limits", "limits_from_spec", "merge_limits", "moves", "target_limits", "limited_joints",
           "hinge_joints", "SCOPES", "HINGE_REACH"]

# What the commands limit by default (``scope``): a character's clips show
# which way its knees and elbows bend (the straight end of their range and
# that they do not bend sideways) but not how far its hips, spine or
# shoulders can go -- a man's walk bounds neither the crouch of a dog's walk
# nor a swim.  So by default only the hinges are held, their flexed end
# widened by HINGE_REACH; ``"all"`` holds every joint to its clips' range.
SCOPES = ("hinges", "all")
HINGE_REACH = math.radians(60.0)   # past the most flexed sample, along its own axis
_HINGE_MAX = math.radians(160.0)   # the widened flexion never reaches a full fold

_TINY = 1e-9  # the narrowest ellipse semi-axis (stereographic units ~ half-angles): a joint that never moves


def _perp(c):
    """``(K, 3)`` unit vectors perpendicular to unit ``c (K, 3)``."""
    pick = np.where((np.abs(c[:, 0]) < 0.9)[:, None], np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    e = cross3(c, pick)
    return e / np.linalg.norm(e, axis=1, keepdims=True)


def _quat_mean(q):
    """``(K, 4)`` sign-aligned mean of samples ``q (N, K, 4)`` (aligned to the
    first sample, then to the first mean), normalised."""
    a = q[0]
    for _ in range(2):
        sgn = np.where(dot4(q, a[None]) < 0.0, -1.0, 1.0)
        a = qnormalize((q * sgn[..., None]).sum(axis=0))
    return a


def limited_joints(skel) -> list:
    """Joints a limit applies to: those with a bone axis, below the pelvis
    (:func:`~.retarget.body_root`: it and the joints above it carry the
    figure's heading, which no joint limit bounds), and not an IK effector or
    pole (:mod:`.ik_rig`: their rotation is a goal in the world, not a joint's)."""
    from .ik_rig import find_ik_rig
    from .retarget import body_root
    axes = bone_axes(skel)
    r = body_root(skel)
    rig = find_ik_rig(skel)
    free = set(rig.effectors) | set(rig.poles)
    above = {r}
    j = r
    while j > 0:
        j = int(skel.parents[j])
        above.add(j)
    out = []
    for j in range(skel.num_joints):
        if j in above or j in free or not np.any(axes[j]):
            continue
        a = int(skel.parents[j])
        while a >= 0 and a not in free:  # a subtree of an effector follows it
            a = int(skel.parents[a])
        if a < 0:
            out.append(j)
    return out


def hinge_joints(skel) -> list:
    """The middle joints of the two-bone limbs -- knees and elbows, a
    quadruped's stifles and front elbows -- among :func:`limited_joints`:
    those :func:`~.body_labels.label_body` reads as ``shin`` or ``forearm``
    (from the body's structure, not names)."""
    from .body_labels import label_body
    labels = label_body(skel).label
    return [j for j in limited_joints(skel) if labels[j] in ("shin", "forearm")]


def _widened(skel, q, joints, reach: float):
    """One more sample ``(1, K, 4)``: for each joint, its sample turned
    furthest from the rest pose, turned ``reach`` radians further about the
    same axis (capped at :data:`_HINGE_MAX`) -- the flexed end of a hinge's
    range moves out, the straight end (at rest) stays."""
    rest = skel.rest_rot[joints]
    r = qmul(qconj(rest)[None], q)                       # (N, K, 4) relative to rest
    w = np.clip(np.abs(r[..., 0]), 0.0, 1.0)
    far = np.argmax(-w, axis=0)                          # least |w|: the largest angle
    rk = r[far, np.arange(len(joints))] * np.sign(r[far, np.arange(len(joints)), 0:1] + 1e-300)
    ang = 2.0 * np.arccos(np.clip(rk[:, 0], -1.0, 1.0))  # (K,)
    new = np.minimum(ang + reach, np.maximum(ang, _HINGE_MAX))
    sn = np.linalg.norm(rk[:, 1:], axis=1)
    n = rk[:, 1:] / np.maximum(sn, 1e-300)[:, None]
    ext = np.concatenate([np.cos(0.5 * new)[:, None], np.sin(0.5 * new)[:, None] * n], axis=1)
    ext = np.where((sn > 1e-6)[:, None], ext, rk)        # a joint that never turns: nothing to widen
    return qmul(rest, ext)[None]


def _tau(m):
    """Twist angles ``(F, K)`` of :func:`~.joint_limits.measure_parts`'s parts, as
    :meth:`~.joint_limits.JointLimits.measure` has them."""
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = 2.0 * np.arctan(m.tb / m.tw)
    return np.where(np.isnan(tau), 0.0, tau)


def _tangent(centre, s, e1, e2):
    """Tangent coordinates ``(N, K, 2)`` at ``centre (K, 3)`` (log map, basis ``e1, e2``) of ``s (N, K, 3)``."""
    cs = dot3(centre[None], s)
    t = s - cs[..., None] * centre[None]
    tn = np.sqrt(dot3(t, t))
    ang = np.arctan2(tn, cs)
    t = t / np.maximum(tn, 1e-300)[..., None]
    return np.stack([ang * dot3(t, e1[None]), ang * dot3(t, e2[None])], axis=-1)


def _fit_ellipse(uv, iters: int = 60):
    """``(K, 2)`` semi-axes ``(a, b)`` of the ellipse on the given axes with the
    least ``a + b`` that holds every point ``uv (N, K, 2)``: with
    ``A = 1/a^2``, ``B = 1/b^2`` the constraints ``u^2 A + v^2 B <= 1`` are
    linear, ``B(A)`` (the largest the points allow) concave and ``a + b``
    convex in ``A``, so a golden-section search finds it.  Least area would
    not do: a knee's clips, flexion with a little sideways noise, fill a thin
    box, whose least-area ellipse is ``sqrt 2`` longer than the box -- a
    knee let bend that much further."""
    u2, v2 = uv[..., 0] ** 2, np.maximum(uv[..., 1] ** 2, 1e-300)
    umax2 = np.maximum(u2.max(axis=0), _TINY ** 2)   # (K,)

    def area_log(x):  # x = log(1 - t), A = t / umax2
        t = -np.expm1(x)
        A = t / umax2
        B = np.maximum((1.0 - u2 * A[None]) / v2, 0.0).min(axis=0)
        return -(1.0 / np.sqrt(A) + 1.0 / np.sqrt(np.maximum(B, 1e-300))), A, B  # -(a + b)

    lo = np.full(umax2.shape, -60.0)
    hi = np.full(umax2.shape, -1e-12)
    g = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = area_log(x1)[0], area_log(x2)[0]
    for _ in range(iters):
        right = f1 > f2              # unimodal: the maximum is left of x2
        hi = np.where(right, x2, hi)
        lo = np.where(right, lo, x1)
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        f1, f2 = area_log(x1)[0], area_log(x2)[0]
    _, A, B = area_log(0.5 * (lo + hi))
    a = 1.0 / np.sqrt(A)
    b = np.where(B > 0.0, 1.0 / np.sqrt(np.maximum(B, 1e-300)), 1e6)
    r = np.stack([np.maximum(a, _TINY), np.clip(b, _TINY, 1e6)], axis=1)
    # rounding: grow until every point is strictly inside
    return r * np.maximum(ellipse_norm(uv, r[None]).max(axis=0), 1.0)[:, None] * (1.0 + 1e-9)


def _principal(centre, s):
    """``(e1, e2, uv)``: the principal directions ``(K, 3)`` (major first) of
    directions ``s (N, K, 3)`` in the plane tangent at ``centre``, and their coordinates."""
    f1 = _perp(centre)
    f2 = cross3(centre, f1)
    P = _tangent(centre, s, f1, f2)
    _, vec = np.linalg.eigh(np.einsum("nki,nkj->kij", P, P))  # ascending: the last column is the major axis
    v1 = vec[:, :, 1]
    e1 = v1[:, :1] * f1 + v1[:, 1:] * f2
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = cross3(centre, e1)
    return e1, e2, _tangent(centre, s, e1, e2)


def derive_limits(skel, samples, margin: float = DEFAULT_MARGIN, joints=None, reach: float = 0.0) -> JointLimits:
    """Limits whose ranges hold every sample pose.

    skel: the skeleton (its bone axes, :func:`bone_axes`); samples: a list of
    ``(F_i, J, 4)`` local-rotation arrays of that skeleton (its clips; add its
    rest pose, ``skel.rest_rot[None]``, so unanimated joints stay where they
    are); margin: the soft margin past each range (radians); joints: indices
    to limit (default :func:`limited_joints`); reach: radians the range is
    widened past the sample furthest from rest (:func:`_widened`; 0: none)."""
    q = np.concatenate([np.asarray(s, np.float64).reshape(-1, skel.num_joints, 4) for s in samples])
    axes = bone_axes(skel)
    if joints is None:
        joints = limited_joints(skel)
    joints = np.asarray(joints, np.int64)
    K = joints.size
    q = q[:, joints]
    if reach > 0.0 and K:
        q = np.concatenate([q, _widened(skel, q, joints, reach)])
    axis = axes[joints]
    ref = _quat_mean(q) if K else np.zeros((0, 4))
    d = qmul(qconj(ref)[None], q)
    s = qrot3(d, axis[None])
    mean = s.sum(axis=0)
    mn = np.linalg.norm(mean, axis=1)
    centre = np.where((mn > 1e-9)[:, None], mean / np.maximum(mn, 1e-300)[:, None], axis)
    # The ellipse: principal axes of the tangent coordinates, centred on the
    # middle of their extent (not the mean: a knee's clips sit mostly near
    # straight, and an ellipse about their mean would let it bend backwards).
    for _ in range(3):
        e1, e2, uv = _principal(centre, s)
        mid = 0.5 * (uv.max(axis=0) + uv.min(axis=0))          # (K, 2)
        dist = np.sqrt(dot2(mid))
        toward = (mid[:, :1] * e1 + mid[:, 1:] * e2) / np.maximum(dist, 1e-300)[:, None]
        centre = np.cos(dist)[:, None] * centre + np.sin(dist)[:, None] * toward
        centre /= np.linalg.norm(centre, axis=1, keepdims=True)
    e1, e2, _ = _principal(centre, s)
    # the ranges from the very measurements apply() makes, so every sample is inside
    zero = np.zeros(K)
    m0 = measure_parts(q, ref, axis, centre, e1, e2, zero)
    tau = _tau(m0)
    tc = np.arctan2(np.sin(tau).sum(axis=0), np.cos(tau).sum(axis=0))  # circular mean
    m1 = measure_parts(q, ref, axis, centre, e1, e2, tc)
    dt = _tau(m1)
    radii = _fit_ellipse(np.stack([m1.z1, m1.z2], axis=-1))
    margins = np.full(K, float(margin))
    swing = 2.0 * np.arctan(radii.max(axis=1)) + margins < math.pi - 1e-6
    tr = np.stack([dt.min(axis=0), dt.max(axis=0)], axis=1)
    tr = tr + np.array([-1.0, 1.0]) * (1e-12 + 1e-12 * np.abs(tr))
    twist = (tr[:, 1] - tr[:, 0]) + 2.0 * margins < 2.0 * math.pi - 1e-6
    names = tuple(skel.names[j] for j in joints)
    return JointLimits(names, ref, axis, centre, e1, e2, radii, swing, tc, tr, twist, margins)


def limits_from_spec(skel, spec: dict) -> JointLimits:
    """Limits given joint by joint (a map file's ``limits``, already checked by
    :mod:`morphplayer.io.mapfile`): ``{joint: {"swing": DEG, "axis": [x, y, z],
    "twist": [LO, HI], "soft": DEG}}`` -- the swing cone's half-angle about
    ``axis`` (a direction in the joint's own frame, the one its child offsets
    are in; default its rest bone direction), the twist range
    about the bone relative to the rest pose, and the soft margin past both
    (default :data:`DEFAULT_MARGIN`).  Measured from the joint's rest rotation.
    Joints not in ``skel`` are a ValueError naming them."""
    missing = [n for n in spec if n not in skel.index]
    if missing:
        raise ValueError(f"limits name joints the target lacks: {', '.join(repr(n) for n in missing[:4])}")
    axes = bone_axes(skel)
    rows = []
    for name, e in spec.items():
        j = skel.index[name]
        b = axes[j]
        if not np.any(b):
            raise ValueError(f"limits: joint {name!r} has no bone (no child), so no swing or twist axis")
        c = np.asarray(e.get("axis", b), np.float64)
        c = c / np.linalg.norm(c)
        sw = e.get("swing")
        if sw is None:
            rad, has_sw = (1e9, 1e9), False
        else:
            rad, has_sw = (max(math.tan(0.5 * math.radians(sw)), _TINY),) * 2, True
        tw = e.get("twist")
        lo, hi = (-math.pi, math.pi) if tw is None else (math.radians(tw[0]), math.radians(tw[1]))
        m = math.radians(e.get("soft", math.degrees(DEFAULT_MARGIN)))
        e1 = cross3(c, b)
        if np.linalg.norm(e1) < 1e-9:
            e1 = _perp(c[None])[0]
        e1 = e1 / np.linalg.norm(e1)
        rows.append((name, skel.rest_rot[j], b, c, e1, cross3(c, e1), rad, has_sw, 0.0, (lo, hi),
                     tw is not None, max(m, 1e-6)))
    cols = list(zip(*rows)) if rows else [()] * 12
    shapes = (None, (-1, 4), (-1, 3), (-1, 3), (-1, 3), (-1, 3), (-1, 2), None, (-1,), (-1, 2), None, (-1,))
    arr = [np.asarray(c, bool) if sh is None else np.asarray(c, np.float64).reshape(sh)
           for c, sh in zip(cols, shapes)]
    return JointLimits(tuple(cols[0]), *arr[1:])


def moves(local_rot, tol: float = 1e-6) -> bool:
    """True when a clip ``(F, J, 4)`` turns some joint by more than ``tol`` radians from its first frame."""
    lr = np.asarray(local_rot)
    if lr.shape[0] < 2:
        return False
    return bool((1.0 - np.abs(dot4(lr[1:], lr[:1]))).max() > 0.125 * tol * tol)  # 1 - cos(x/2) ~ x^2/8


def target_limits(skel, clips, spec=None, margin: float = DEFAULT_MARGIN, scope: str = "all") -> JointLimits | None:
    """The limits a target is known to have, or None: derived from its own
    clips that move (``clips``: ``(F_i, J, 4)`` local rotations on ``skel``,
    with its rest pose, so joints its clips leave alone stay put), each joint
    a map file's ``spec`` gives (:func:`limits_from_spec`) replaced by that.
    ``scope`` (:data:`SCOPES`): ``"all"`` derives every :func:`limited_joints`
    joint's range; ``"hinges"`` (the commands' default) only
    :func:`hinge_joints`', widened by :data:`HINGE_REACH` at the flexed end."""
    if scope not in SCOPES:
        raise ValueError(f"limits scope must be one of {', '.join(SCOPES)}, not {scope!r}")
    moving = [np.asarray(c) for c in clips if moves(c)]
    hinges = scope == "hinges"
    joints = hinge_joints(skel) if hinges else None
    derived = (derive_limits(skel, moving + [skel.rest_rot[None]], margin, joints=joints,
                             reach=HINGE_REACH if hinges else 0.0)
               if moving and (joints is None or joints) else None)
    given = limits_from_spec(skel, spec) if spec else None
    return merge_limits(derived, given)


def merge_limits(base: JointLimits | None, over: JointLimits | None) -> JointLimits | None:
    """``base`` with every joint ``over`` names replaced by ``over``'s limits."""
    if base is None or base.num_joints == 0:
        return over
    if over is None or over.num_joints == 0:
        return base
    keep = np.array([n not in set(over.names) for n in base.names], bool)
    b = base.select(keep)
    return JointLimits(b.names + over.names,
                       *(np.concatenate([getattr(b, f), getattr(over, f)]) for f in ARRAY_FIELDS))
