"""``map suggest`` over every ordered pair of the labelled corpus, pooled by kind of pair.

    .venv/bin/python benchmarks/bench_corpus.py [--verbose] [--json OUT.json] [--only NAME,...]
                                                [--for-morph] [--one-to-one]

The corpus is ``$MORPHPLAYER_TEST_DATA/corpus`` (22 real skeletons with motion,
each with per-joint anatomical labels, see its README) plus the label files of
our own and the shared test data in ``tests/data/labels/``.  Every ordered pair
(source, target) of different files is suggested and scored with the rule of
``shared/tools/score_labels.py`` (imported, so the two cannot disagree):

- a pair is right when the two joints' labels agree (the same label; both
  spine_lower/spine/chest; legs onto a fish's or snake's tail), as written or
  read the other way round (a fish's tail onto legs: issue 11's one-to-many;
  the "one-way" column is score_labels' rule as written, the figure before);
- required targets are the target joints whose label is a core label
  (pelvis, neck, head, limbs) that the source also has.

Pairs are pooled by kind (biped-biped, biped-quadruped both ways,
quadruped-quadruped, and the rest: fish, snakes, insects) into precision
(right / suggested) and recall (required targets reached / required), and
time per pair is reported with its growth in joints.  "1:1 ceiling" is the
recall a one-to-one map could reach; the default maps pass it with
one-to-many segment groups (a man's neck on a horse's three neck joints:
core/label_groups.py), which ``--one-to-one`` leaves out.  Files that do not load
are listed with their one-line error.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path

from common import DATA, ROOT, machine

sys.path.insert(0, str(ROOT))

from morphplayer.errors import InputError  # noqa: E402
from morphplayer.io.load import load_motion_and_asset  # noqa: E402

OWN_LABELS = ROOT / "tests" / "data" / "labels"


def _scorer():
    path = DATA.parent / "tools" / "score_labels.py"
    spec = importlib.util.spec_from_file_location("score_labels", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def label_files():
    """``[(name, label dict, file path)]``: the corpus, then our own label files."""
    out = []
    corpus = DATA / "corpus"
    for lf in sorted((corpus / "labels").glob("*.json")):
        doc = json.loads(lf.read_text())
        out.append((lf.stem, doc, corpus / doc["file"]))
    for lf in sorted(OWN_LABELS.glob("*.json")) if OWN_LABELS.is_dir() else []:
        doc = json.loads(lf.read_text())
        # Our label files name their file relative to the test data or the project.
        f = doc["file"]
        path = (ROOT / f[len("project:"):]) if f.startswith("project:") else (DATA / f)
        out.append((lf.stem, doc, path))
    return out


def load_all(only=None):
    """``(loaded, failed)``: loaded ``[(name, labels doc, motion, asset)]``."""
    loaded, failed = [], []
    for name, doc, path in label_files():
        if only and name not in only:
            continue
        try:
            motion, asset = load_motion_and_asset(path)
        except InputError as e:
            failed.append((name, str(e)))
            continue
        loaded.append((name, doc, motion, asset))
    return loaded, failed


def pool_key(ks: str, kt: str) -> str:
    pair = tuple(sorted((ks, kt)))
    if pair in (("biped", "biped"), ("biped", "quadruped"), ("quadruped", "quadruped")):
        return "-".join(pair)
    return "other"


def score(sc, pairs, S, T, both_ways=True):
    """``(right, suggested, reached, required, wrong, missed)`` by score_labels' rule,
    read both ways where ``both_ways``: a pair is right when it is right as
    written or in the map read the other way round (score_labels counts a man's
    legs onto a fish's tail right, so a fish's tail onto a man's legs, the same
    correspondence, is right too); ``both_ways=False``: score_labels' one-way rule."""
    ls, lt = S["labels"], T["labels"]

    def ok(a, b):
        return sc.same(ls[a], lt[b], T["kind"]) or (both_ways and sc.same(lt[b], ls[a], S["kind"]))
    good = [p for p in pairs if p[0] in ls and p[1] in lt and ok(*p)]
    wrong = [(p[0], ls.get(p[0]), p[1], lt.get(p[1])) for p in pairs if p not in good]
    have = set(ls.values())
    need = [t for t, lab in lt.items() if lab in sc.CORE and lab in have]
    hit = {t for _, t in good}
    missed = [(t, lt[t]) for t in need if t not in hit]
    return len(good), len(pairs), len(need) - len(missed), len(need), wrong, missed


def one_to_one_ceiling(sc, S, T) -> int:
    """How many required targets any one-to-one map can reach: per label (the
    spine class as one), no more targets than the source has joints of it (a
    horse's three neck joints from a man's one need one-to-many pairs)."""
    from collections import Counter
    def key(lab):
        return "spine" if lab in sc.SPINE else lab
    have_s = Counter(key(v) for v in S["labels"].values())
    have = set(S["labels"].values())
    need = Counter(key(lab) for lab in T["labels"].values() if lab in sc.CORE and lab in have)
    return sum(min(n, have_s[k]) for k, n in need.items())


def run(loaded, suggest, verbose=False, **kw):
    sc = _scorer()
    rows = []
    for sname, S, sm, sa in loaded:
        for tname, T, tm, ta in loaded:
            if sname == tname:
                continue
            t0 = time.perf_counter()
            pairs = suggest(sm, tm, sa, ta, **kw)
            dt = time.perf_counter() - t0
            right, n, reached, need, wrong, missed = score(sc, pairs, S, T)
            rows.append({"source": sname, "target": tname, "kind": pool_key(S["kind"], T["kind"]),
                         "kinds": f"{S['kind']}->{T['kind']}", "right": right, "suggested": n,
                         "right_one_way": score(sc, pairs, S, T, both_ways=False)[0],
                         "reached": reached, "required": need, "seconds": dt,
                         "ceiling": one_to_one_ceiling(sc, S, T),
                         "joints": (sm.skeleton.num_joints, tm.skeleton.num_joints),
                         "wrong": wrong, "missed": missed, "pairs": pairs})
            if verbose:
                print(f"{sname} -> {tname}: {right}/{n} right, {reached}/{need} reached, {dt * 1e3:.0f} ms",
                      file=sys.stderr)
                for w in wrong:
                    print(f"    wrong  {w[0]} ({w[1]}) -> {w[2]} ({w[3]})", file=sys.stderr)
                for m in missed:
                    print(f"    missed {m[0]} ({m[1]})", file=sys.stderr)
    return rows


def summarise(rows):
    pools = {}
    for r in rows:
        p = pools.setdefault(r["kind"], [0, 0, 0, 0, 0, 0, 0])
        p[6] += r.get("right_one_way", r["right"])
        p[0] += r["right"]
        p[1] += r["suggested"]
        p[2] += r["reached"]
        p[3] += r["required"]
        p[4] += 1
        p[5] += r["ceiling"]
    return {k: {"precision": v[0] / max(v[1], 1), "recall": v[2] / max(v[3], 1), "pairs": v[4],
                "right": v[0], "suggested": v[1], "reached": v[2], "required": v[3],
                "ceiling": v[5] / max(v[3], 1), "precision_one_way": v[6] / max(v[1], 1)}
            for k, v in sorted(pools.items())}


def default_suggest(sm, tm, sa, ta, for_morph=False, one_to_many=True):
    from morphplayer.core.suggest import suggest_mapping
    return [(p.source, p.target) for p in suggest_mapping(sm.skeleton, tm.skeleton, source_motion=sm,
                                                           target_motion=tm, for_morph=for_morph,
                                                           one_to_many=one_to_many)]


def morph_valid_share(loaded, rows) -> float:
    """Share of the suggested maps that the morph's meta-skeleton accepts."""
    from morphplayer.core.meta_skeleton import meta_conflict
    skel = {name: m.skeleton for name, _, m, _ in loaded}
    ok = 0
    for r in rows:
        S, T = skel[r["source"]], skel[r["target"]]
        pairs = [(S.index[a], T.index[b]) for a, b in r["pairs"]]
        ok += bool(pairs) and meta_conflict(S, T, pairs) is None
    return ok / max(len(rows), 1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--verbose", action="store_true", help="each pair's wrong pairs and misses on stderr")
    ap.add_argument("--json", metavar="OUT", help="write every pair's row to OUT")
    ap.add_argument("--only", help="comma-separated file names (label stems) to restrict to")
    ap.add_argument("--for-morph", action="store_true", help="score the maps the morph accepts (map suggest --for-morph)")
    ap.add_argument("--one-to-one", action="store_true", help="maps without the one-to-many segment groups")
    args = ap.parse_args()
    only = set(args.only.split(",")) if args.only else None
    loaded, failed = load_all(only)
    corpus_names = {lf.stem for lf in (DATA / "corpus" / "labels").glob("*.json")}
    rows = run(loaded, default_suggest, args.verbose, for_morph=args.for_morph, one_to_many=not args.one_to_one)
    print(f"machine: {machine()}")
    print(f"{len(loaded)} skeletons loaded, {len(rows)} ordered pairs"
          f"{' (maps for the morph: --for-morph)' if args.for_morph else ''}; "
          f"{morph_valid_share(loaded, rows):.1%} of the maps build the morph's meta-skeleton")
    for name, err in failed:
        print(f"  not loaded: {name}: {err}")
    print(f"{'pool':<22}{'pairs':>6}{'precision':>11}{'recall':>8}{'1:1 ceiling':>13}{'one-way':>9}")
    for k, v in summarise(rows).items():
        print(f"{k:<22}{v['pairs']:>6}{v['precision']:>11.3f}{v['recall']:>8.3f}{v['ceiling']:>13.3f}"
              f"{v['precision_one_way']:>9.3f}"
              f"   ({v['right']}/{v['suggested']} right, {v['reached']}/{v['required']} reached)")
    corpus_only = [r for r in rows if r["source"] in corpus_names and r["target"] in corpus_names]
    if len(corpus_only) < len(rows):
        print("the corpus alone (no own or shared-data files):")
        for k, v in summarise(corpus_only).items():
            print(f"{k:<22}{v['pairs']:>6}{v['precision']:>11.3f}{v['recall']:>8.3f}{v['ceiling']:>13.3f}")
    kinds = {}
    for r in rows:
        if r["kind"] == "other":
            kinds.setdefault(r["kinds"], []).append(r)
    if kinds:
        print("fish, snakes, insects and others, by kind of pair:")
        for k, rs in sorted(kinds.items()):
            v = summarise(rs)["other"]
            print(f"  {k:<24}{v['pairs']:>4}  precision {v['precision']:.3f} recall {v['recall']:.3f}"
                  f" (one-way precision {v['precision_one_way']:.3f})")
    per_file = {}
    for r in rows:
        for side in ("source", "target"):
            f = per_file.setdefault(r[side], [0, 0, 0, 0])
            f[0] += r["right"]
            f[1] += r["suggested"]
            f[2] += r["reached"]
            f[3] += r["required"]
    print("per file (as source or target):")
    for name, (a, b, c, d) in sorted(per_file.items()):
        print(f"  {name:<32} precision {a / max(b, 1):.3f} recall {c / max(d, 1):.3f}")
    secs = sorted(rows, key=lambda r: r["seconds"])
    med = secs[len(secs) // 2]["seconds"] if secs else 0.0
    print(f"time per pair: median {med * 1e3:.0f} ms, max {secs[-1]['seconds'] * 1e3:.0f} ms "
          f"({secs[-1]['source']} -> {secs[-1]['target']}, joints {secs[-1]['joints']})" if secs else "")
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine(), "rows": rows,
                                                "pools": summarise(rows)}, indent=1))


if __name__ == "__main__":
    main()
