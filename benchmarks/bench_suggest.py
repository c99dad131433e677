"""``map suggest`` against hand-written reference maps: precision, recall, time.

    .venv/bin/python benchmarks/bench_suggest.py [--markdown] [--verbose]

The cases (tests/core/suggest_cases.py, specs in tests/data/suggest/) are CMU
skeletons against other CMU subjects (same names), against CMU skeletons
renamed into Mixamo / Unreal / 3ds Max Biped / Blender Rigify conventions or
into names that say nothing (with joints removed and added, rotated, scaled,
rest frames randomised, an A-pose and an asymmetric pose), and human <->
quadruped (Fox.glb, map written by hand).  "unseen" marks conventions the
name vocabulary was not written for.

precision = right suggested pairs / suggested pairs; recall = reference pairs
found / reference pairs; hi-wrong = wrong pairs with confidence > 0.9.
Targets (issue 3): >= 0.95 within a species, >= 0.80 human <-> quadruped,
no hi-wrong.
"""
from __future__ import annotations

import sys

from common import ROOT, machine, timeit

sys.path.insert(0, str(ROOT))

from morphplayer.core.suggest import suggest_mapping  # noqa: E402
from tests.core.suggest_cases import CASES, build_case, evaluate  # noqa: E402


def main():
    md = "--markdown" in sys.argv
    verbose = "--verbose" in sys.argv
    rows, totals = [], {}
    for case in CASES:
        name, kind = case[0], case[1]
        try:
            src, tgt, ref, acc = build_case(case)
        except FileNotFoundError as e:
            print(f"skip {name}: {e} not found (set MORPHPLAYER_TEST_DATA)", file=sys.stderr)
            continue
        pairs = suggest_mapping(src, tgt)
        t = timeit(lambda: suggest_mapping(src, tgt), repeat=5, warmup=1)["median_ms"]
        ev = evaluate(pairs, ref, acc)
        rows.append((name, kind, src.num_joints, tgt.num_joints, ev, t))
        tot = totals.setdefault(kind, [0, 0, 0, 0, 0])
        found = round(ev["recall"] * ev["reference"])
        for k, v in enumerate((ev["right"], ev["suggested"], found, ev["reference"], len(ev["high_wrong"]))):
            tot[k] += v
        if verbose:
            for w in ev["wrong"]:
                print(f"  {name}: wrong {w}", file=sys.stderr)
            for m in ev["missing"]:
                print(f"  {name}: missing {m}", file=sys.stderr)
    print(f"machine: {machine()}")
    hdr = ("case", "kind", "J src", "J tgt", "suggested", "reference", "precision", "recall", "hi-wrong",
           "min conf right", "max conf wrong", "ms")
    if md:
        print("| " + " | ".join(hdr) + " |")
        print("|" + "---|" * len(hdr))
    else:
        print(f"{'case':<46}{'kind':<8}{'Js':>4}{'Jt':>4}{'sugg':>6}{'ref':>5}{'prec':>7}{'recall':>8}"
              f"{'hiW':>5}{'minR':>6}{'maxW':>6}{'ms':>7}")
    for name, kind, js, jt, ev, t in rows:
        mr = f"{ev['min_conf_right']:.2f}" if ev["min_conf_right"] is not None else "-"
        mw = f"{ev['max_conf_wrong']:.2f}" if ev["max_conf_wrong"] is not None else "-"
        vals = (name, kind, js, jt, ev["suggested"], ev["reference"], f"{ev['precision']:.3f}",
                f"{ev['recall']:.3f}", len(ev["high_wrong"]), mr, mw, f"{t:.1f}")
        if md:
            print("| " + " | ".join(str(v) for v in vals) + " |")
        else:
            print(f"{name:<46}{kind:<8}{js:>4}{jt:>4}{vals[4]:>6}{vals[5]:>5}{vals[6]:>7}{vals[7]:>8}"
                  f"{vals[8]:>5}{mr:>6}{mw:>6}{vals[11]:>7}")
    print()
    print("totals (pairs pooled over the cases of a kind):")
    for kind, (right, sugg, found, ref, hi) in totals.items():
        print(f"  {kind:<8} precision {right}/{sugg} = {right / max(sugg, 1):.3f}   "
              f"recall {found}/{ref} = {found / max(ref, 1):.3f}   confidence > 0.9 and wrong: {hi}")


if __name__ == "__main__":
    main()
