"""``morphplayer batch [JOB.yaml|JOB.json] [flags] -o OUT``: a clip library onto
many characters, on Dask distributed (:mod:`morphplayer.batch`).

Flags fill in or override the job file's keys.  Exit status: 0 every task
done and matching its golden; 1 some task failed or differs (each listed
with its one-line error, the others done); 2 a bad job (nothing run).
"""
from __future__ import annotations

import os


def register(sub):
    p = sub.add_parser(
        "batch", help="retarget clips onto many characters (Dask: local processes or a cluster)",
        description="Run every (clip, target) pair of a job -- retarget, BVH/GLB, contact sheet, MP4, "
                    "golden comparison -- and transition pairs, as Dask tasks: a LocalCluster by default, "
                    "or a running cluster with --scheduler.  OUT/manifest.jsonl records each finished task "
                    "with the hash of its inputs and options: a rerun skips what is done, a killed run "
                    "resumes.  Writes OUT/summary.json and OUT/index.html (every contact sheet).")
    p.add_argument("job", nargs="?", metavar="JOB", help="job file (.yaml/.yml or .json; see morphplayer.batch.jobfile)")
    p.add_argument("-o", "--output", metavar="OUT", help="output folder (the job's 'out')")
    p.add_argument("--sources", nargs="+", metavar="GLOB", help="source clips (globs or FILE.glb#Anim)")
    p.add_argument("--targets", nargs="+", metavar="SPEC", help="target characters")
    p.add_argument("--map", metavar="suggest|MAP|TEMPLATE",
                   help="'suggest' (default), one map for all, or a template like maps/{source}__{target}.json")
    p.add_argument("--outputs", metavar="KINDS", help="comma-separated: bvh,glb,sheet,mp4 (default bvh,sheet)")
    p.add_argument("--transition", nargs=2, action="append", metavar=("A", "B"), help="also morph A into B")
    p.add_argument("--golden", metavar="DIR", help="compare with an earlier batch's output folder")
    p.add_argument("--size", metavar="WxH", help="sheet/MP4 frame size (default 320x180)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local workers (default: the CPU count, at most 8)")
    p.add_argument("--threads", action="store_true", help="local workers as threads of this process")
    p.add_argument("--group", type=int, default=1, metavar="K",
                   help="pairs per Dask task (default 1); on a large cluster K > 1 spares the scheduler")
    p.add_argument("--retry-failed", action="store_true", help="rerun tasks that failed before on the same input")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("--units", metavar="U[,U]", help="as for retarget (SOURCE,TARGET)")
    p.add_argument("--up", metavar="AXIS[,AXIS]", help="as for retarget")
    p.add_argument("--align-pose", metavar="P[,P]", help="as for retarget")
    p.set_defaults(func=run)


def _doc(args) -> tuple:
    """``(document, base folder, job path, text)``: the job file's, with the
    flags laid over it (flag paths relative to the current folder)."""
    from pathlib import Path

    from ..batch.jobfile import read_job_doc
    doc, base, path, text = {}, Path.cwd(), None, ""
    if args.job:
        path = Path(args.job)
        doc, text = read_job_doc(path)
        base = path.parent
    if isinstance(doc, dict):
        rel = lambda v: str((Path.cwd() / v).resolve())
        flags = {"out": args.output and rel(args.output), "sources": args.sources and [rel(s) for s in args.sources],
                 "targets": args.targets and [rel(t) for t in args.targets],
                 "map": args.map and (args.map if args.map == "suggest" else rel(args.map)),
                 "outputs": args.outputs, "golden": args.golden and rel(args.golden), "size": args.size,
                 "units": args.units, "up": args.up, "align_pose": args.align_pose,
                 "transitions": args.transition and [{"a": rel(a), "b": rel(b)} for a, b in args.transition]}
        doc = {**doc, **{k: v for k, v in flags.items() if v}}
    return doc, base, path, text


def run(args) -> int:
    from ..batch.jobfile import job_from_dict
    from ..batch.runner import run_batch
    from ..errors import InputError
    try:
        import distributed  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError as e:
        raise InputError("batch", f"needs Dask distributed and tqdm ({e.name} is missing): "
                                  f"pip install 'morphplayer[batch]'") from None
    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise InputError("--workers", f"{args.workers} is outside 1 .. 1024")
    doc, base, path, text = _doc(args)
    job = job_from_dict(doc, base, path, text)
    workers = args.workers or max(1, min(8, os.cpu_count() or 1))
    res = run_batch(job, scheduler=args.scheduler, workers=workers, threads=args.threads, quiet=args.quiet,
                    retry_failed=args.retry_failed, group=args.group)
    return res.exit_code
