"""Crossfade against inertialization: the peak joint acceleration through the window.

    .venv/bin/python benchmarks/bench_blends.py [--json OUT.json]

Pairs (each with the session's own matching, ``at = auto``):

- the built-in morph, ``assets/demo.scene.json`` (dog -> man, 38 meta
  joints, both walks looping), at the scene's window (1.5 s) and a short one
  (0.5 s);
- a real pair, CMU 02_01 (walk, subject 2) -> 07_01 (walk, subject 7: other
  bone lengths), through the map ``morphplayer map suggest --for-morph``
  writes for it, windows of 1.0 s and 0.5 s.

For each blend (``crossfade`` with its default smoothstep curve,
``inertialize``) the meta-skeleton's poses are evaluated as the ``transition``
command bakes them, at A's frame rate, from 2 frames before the window to 2
after it; FK gives every meta joint's world position; the acceleration is
the central second difference ``(p[k+1] - 2 p[k] + p[k-1]) / dt^2``.  Figures,
in figure heights per second squared (the taller side's rest height):

- ``peak``: the largest over joints and frames of the window (the switch and
  the window's end included);
- ``p99``: the 99th percentile over the same joints and frames;
- ``switch``: the largest at the window's first frame (where inertialization
  switches: the velocity the method drops -- an offset moving away from zero
  or across its axis -- shows here);
- ``clips``: peak and p99 over the two clips alone (every frame of A and of
  B, the same joints): what the motion itself does, for scale (a capture's
  peak is its worst glitch).

Both blends sample the clips the same way (slerp between frames); the
clips' own frame-to-frame changes of velocity are in every figure, so a
blend that adds nothing stays near ``clips``.  These figures do not depend
on the machine.  Last, the player's cost: ``Session.evaluate(t)`` (one
character, skinning matrices included) at 60 times inside the built-in
morph's window, median per call, for each blend (inertialization samples B
by the readable path, :meth:`MorphRig.pose`, then draws it with
:meth:`MorphRig.skin_pose`).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from common import DATA, machine, timeit

from morphplayer.core.fk import fk
from morphplayer.core.inertialize import BLENDS
from morphplayer.resources import assets_dir


def _positions(session, t):
    if session.inertial is not None:
        lr, root, lp, _ = session.inertial.pose(t)
    else:
        ta, tb, w = session.plan.times(t)
        lr, root, lp = session.rig.pose(ta, tb, w)
    return fk(session.meta.skeleton, lr, root, lp)[1]


def _acc(P, dt):
    return np.linalg.norm(P[2:] - 2.0 * P[1:-1] + P[:-2], axis=-1) / dt ** 2  # (F-2, M)


def _clip_acc(session):
    """``(peak, p99)`` acceleration of the two clips alone on the meta joints (their own frames)."""
    rig = session.rig
    accs = []
    for s, c in enumerate(session.characters):
        m = c.motion
        t = np.arange(m.num_frames) / m.fps
        lr, root, lp = rig.pose(t, t, np.full(t.shape, float(s)))
        accs.append(_acc(fk(rig.meta.skeleton, lr, root, lp)[1], 1.0 / m.fps).ravel())
    a = np.concatenate(accs)
    return float(a.max()), float(np.percentile(a, 99))


def measure(session, length):
    session.set_transition(length=length, blend="crossfade")
    fps = session.a.motion.fps
    dt = 1.0 / fps
    t0, t1 = session.window
    t = t0 + np.arange(-2, int(round((t1 - t0) * fps)) + 3) * dt
    height = max(session.meta.a.height(), session.meta.b.height())
    cp, c99 = _clip_acc(session)
    row = {"length_s": length, "at": [round(session.plan.a_start, 4), round(session.plan.b_start, 4)],
           "clips": {"peak": cp / height, "p99": c99 / height}}
    for blend in BLENDS:
        session.set_transition(blend=blend)
        a = _acc(_positions(session, t), dt) / height  # row k is frame k + 1 of t: the switch is row 1
        row[blend] = {"peak": float(a.max()), "p99": float(np.percentile(a, 99)), "switch": float(a[1].max())}
    session.set_transition(blend="crossfade")
    return row


def cmu_session(tmp):
    from morphplayer.cli import main
    from morphplayer.player import session_from_files
    from morphplayer.player.session import TransitionSettings
    a, b = DATA / "bvh" / "02_01.bvh", DATA / "bvh" / "07_01.bvh"
    mp = Path(tmp) / "02_to_07.json"
    import contextlib
    import io
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        rc = main(["map", "suggest", str(a), str(b), "--for-morph", "-o", str(mp)])
    if rc != 0:
        raise SystemExit(f"map suggest failed ({rc})")
    return session_from_files(str(a), str(b), str(mp), transition=TransitionSettings(length=1.0))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the figures here too")
    args = ap.parse_args(argv)
    from morphplayer.player import load_session
    rows = {}
    demo = load_session(assets_dir() / "demo.scene.json")
    rows["dog -> man (built-in)"] = [measure(demo, L) for L in (1.5, 0.5)]
    cost = {}
    t0, t1 = demo.window
    times = np.linspace(t0, t1, 62)[1:-1]
    for blend in BLENDS:
        demo.set_transition(blend=blend)
        r = timeit(lambda: [demo.evaluate(t) for t in times], repeat=9)
        cost[blend] = r["median_ms"] / len(times) * 1e3
    demo.set_transition(blend="crossfade")
    with tempfile.TemporaryDirectory() as tmp:
        cmu = cmu_session(tmp)
        rows["CMU 02_01 -> 07_01 (map suggest --for-morph)"] = [measure(cmu, L) for L in (1.0, 0.5)]
    print(f"machine: {machine()}")
    print("joint acceleration through the window, figure heights / s^2: peak / p99 / at the switch")
    print(f"{'pair':46s} {'window':>6s} {'clips peak/p99':>15s} {'crossfade':>20s} {'inertialize':>20s}")
    for name, rs in rows.items():
        for r in rs:
            c = r["clips"]
            cells = [f"{r[b]['peak']:6.1f}/{r[b]['p99']:5.1f}/{r[b]['switch']:5.1f}" for b in BLENDS]
            print(f"{name:46s} {r['length_s']:5.2f}s {c['peak']:8.1f}/{c['p99']:5.1f}  {cells[0]:>20s} {cells[1]:>20s}")
    print("Session.evaluate(t) inside the window (built-in morph), median per call: "
          + ", ".join(f"{b} {us:.0f} us" for b, us in cost.items()))
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine(), "rows": rows, "evaluate_us": cost},
                                              indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
