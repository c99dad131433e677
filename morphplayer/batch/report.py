"""A batch's reports: ``OUT/summary.json`` and ``OUT/index.html``.

summary.json::

    {"tasks": N, "ok": n, "failed": n, "golden_differs": n, "skipped": n,
     "ran": n, "seconds": s, "startup_seconds": s (cluster start),
     "tasks_per_second": r (from submission to the last result), "workers": w,
     "scheduler": "tcp://...", "dashboard": URL | null,
     "failures": [{"id", "error"}], "golden_failures": [{"id", "message"}],
     "results": [{"id", "kind", "a", "b", "status", "error", "golden",
                  "outputs": [paths relative to OUT], "seconds", "worker",
                  "skipped"}]}

index.html: one row per task (source, target, status, one-line error,
links to its outputs) with its contact sheet, paths relative to OUT, so the
folder can be moved or served as it is.
"""
from __future__ import annotations

import html
import json
from pathlib import Path
from urllib.parse import quote

from ..errors import atomic_write

__all__ = ["summary_doc", "write_summary", "write_index"]


def summary_doc(tasks, records: dict, skipped: set, meta: dict) -> dict:
    """The summary dict: ``records`` by task id (this run's and the
    manifest's), ``skipped`` the ids done before this run, ``meta`` adds
    ``seconds``, ``workers``, ``scheduler``, ``dashboard`` ... as they are."""
    results = []
    for t in tasks:
        r = records.get(t.id) or {"status": "failed", "error": "not run", "outputs": []}
        results.append({"id": t.id, "kind": t.kind, "a": t.a, "b": t.b, "status": r["status"],
                        "error": r.get("error"), "golden": r.get("golden"),
                        "outputs": [f"{t.id}/{o['path']}" for o in r.get("outputs", [])],
                        "seconds": r.get("seconds"), "worker": r.get("worker"), "skipped": t.id in skipped})
    fails = [{"id": r["id"], "error": r["error"]} for r in results if r["status"] != "ok"]
    gold = [{"id": r["id"], "message": r["golden"]["message"]} for r in results
            if r["status"] == "ok" and r["golden"] and not r["golden"]["ok"]]
    doc = {"tasks": len(results), "ok": sum(r["status"] == "ok" for r in results), "failed": len(fails),
           "golden_differs": len(gold), "skipped": len(skipped), "ran": len(results) - len(skipped)}
    doc.update(meta)
    doc.update(failures=fails, golden_failures=gold, results=results)
    return doc


def write_summary(folder, doc: dict) -> Path:
    p = Path(folder) / "summary.json"
    with atomic_write(p, "w") as f:
        f.write(json.dumps(doc, indent=1) + "\n")
    return p


_STYLE = """body{font:14px system-ui,sans-serif;margin:1.5em;background:#fafafa;color:#222}
table{border-collapse:collapse;width:100%}td,th{border-bottom:1px solid #ddd;padding:6px;vertical-align:top;
text-align:left}img{max-width:640px;width:100%}.failed{color:#b00}.differs{color:#a60}code{font-size:12px}"""


def write_index(folder, doc: dict) -> Path:
    """Write ``folder/index.html`` for summary ``doc``."""
    e = html.escape
    rows = []
    for r in doc["results"]:
        status = r["status"]
        if status == "ok" and r["golden"] and not r["golden"]["ok"]:
            status = "differs"
        links = " ".join(f'<a href="{quote(o)}">{e(Path(o).name)}</a>' for o in r["outputs"])
        sheet = next((o for o in r["outputs"] if o.endswith("/contact_sheet.png")), None)
        img = f'<img src="{quote(sheet)}" alt="{e(r["id"])} contact sheet" loading="lazy">' if sheet else ""
        why = r["error"] or (r["golden"] or {}).get("message") or ""
        rows.append(f'<tr id="{e(r["id"])}" class="{status}"><td><b>{e(r["id"])}</b><br>{e(r["kind"])}<br>'
                    f'<code>{e(Path(r["a"].split("#")[0]).name)}</code> &rarr; '
                    f'<code>{e(Path(r["b"].split("#")[0]).name)}</code></td>'
                    f'<td class="{status}">{e(status)}<br><small>{e(why)}</small></td><td>{links}</td>'
                    f'<td>{img}</td></tr>')
    head = (f'{doc["tasks"]} tasks: {doc["ok"]} ok, {doc["failed"]} failed, {doc["golden_differs"]} differ '
            f'from the golden; {doc["ran"]} run now, {doc["skipped"]} done before')
    text = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>morphplayer batch</title>"
            f"<style>{_STYLE}</style></head><body><h1>morphplayer batch</h1><p>{e(head)}</p>\n<table>"
            "<tr><th>task</th><th>status</th><th>outputs</th><th>contact sheet</th></tr>\n"
            + "\n".join(rows) + "\n</table></body></html>\n")
    p = Path(folder) / "index.html"
    with atomic_write(p, "w") as f:
        f.write(text)
    return p
