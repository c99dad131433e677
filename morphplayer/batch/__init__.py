"""``morphplayer batch``: retarget a clip library onto many characters on Dask.

- :mod:`.jobfile` reads a job (YAML/JSON file or command-line flags) into a
  :class:`~.jobfile.Job`: sources, targets, maps, outputs, transitions;
- :mod:`.tasks` expands it into :class:`~.tasks.Task` s, one per (clip,
  target) pair or transition pair, each with a key hashing its inputs'
  contents and options;
- :mod:`.worker` runs one task on a Dask worker, which keeps one EGL context
  and its loaded characters for its life (:class:`~.worker.WorkerState`);
- :mod:`.manifest` records each finished task (outputs, sizes, hashes) so a
  rerun skips what is done and a killed run resumes;
- :mod:`.report` writes ``summary.json`` and ``index.html``;
- :mod:`.runner` drives the cluster (a LocalCluster or ``--scheduler``).
"""
