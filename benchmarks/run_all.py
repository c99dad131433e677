"""Run every benchmark in sequence (``make bench``); not part of the test suite.

Each script prints its own table with the machine; three.js comparisons
install npm's ``three`` into a temporary folder outside the repository, and
are skipped with a message where node/npm are missing.  Figures are only
comparable within one run (ratios), so run this on a quiet machine.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPTS = [
    ["bench_bvh_fk.py"],
    ["bench_retarget.py"],
    ["bench_suggest.py", "--markdown"],
    ["bench_corpus.py"],
    ["bench_corpus.py", "--for-morph"],
    ["bench_suggest_growth.py"],
    ["bench_session.py"],
    ["bench_match.py"],
    ["bench_render.py"],
    ["bench_ui.py"],
    ["bench_units.py"],
    ["bench_fk_scale.py"],
    ["bench_blends.py"],
    ["bench_batch.py"],
    ["bench_contacts.py"],
]


def main() -> int:
    failed = []
    for cmd in SCRIPTS:
        print(f"\n=== {' '.join(cmd)}", flush=True)
        r = subprocess.run([sys.executable, str(HERE / cmd[0]), *cmd[1:]], cwd=HERE.parent)
        if r.returncode:
            failed.append(cmd[0])
    if failed:
        print(f"\nfailed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
