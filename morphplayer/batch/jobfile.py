"""A batch job: what to retarget onto what, and what to write.

Job file (YAML ``.yaml``/``.yml``, else JSON); paths and globs are relative
to the job file's folder (flags: to the current folder)::

    out: results                      # output folder (or -o)
    sources: ["bvh/*.bvh", "gltf/Fox.glb#Walk"]   # clips: globs or specs
    targets: ["corpus/files/quaternius_knight.glb", "bvh/02_01.bvh"]
    map: suggest                      # or one MAP.json for all, or a template
                                      # "maps/{source}__{target}.json" (file
                                      # stems), or {TARGET: MAP or suggest}
    outputs: [bvh, glb, sheet, mp4]   # per pair (default [bvh, sheet])
    transitions:                      # morphs A -> B (a meta-skeleton BVH,
      - {a: bvh/02_01.bvh, b: bvh/07_01.bvh}   # its report, and a sheet)
    golden: earlier_results           # compare with an earlier batch's output
    size: 320x180                     # sheet / MP4 frame size
    mp4_fps: 30                       # MP4 frame rate (default: the clip's)
    units: auto                       # --units/--up/--align-pose, as the
    up: auto                          # other commands spell them (SOURCE,TARGET)
    align_pose: rest

Unknown keys are errors (a typo must not be ignored).  A glob that matches
nothing or a missing file is an error of the job (exit 2, nothing run); a
file that fails to load or retarget fails its own tasks only.
"""
from __future__ import annotations

import glob
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError

__all__ = ["OUTPUT_KINDS", "Job", "read_job", "read_job_doc", "job_from_dict"]

OUTPUT_KINDS = ("bvh", "glb", "sheet", "mp4")
KEYS = {"out", "sources", "targets", "map", "outputs", "transitions", "golden", "size", "mp4_fps",
        "units", "up", "align_pose", "sheet_frames"}
FLAGS = {"out": "-o", "sources": "--sources", "targets": "--targets", "map": "--map", "outputs": "--outputs",
         "transitions": "--transition", "golden": "--golden", "size": "--size", "units": "--units", "up": "--up",
         "align_pose": "--align-pose"}


@dataclass
class Job:
    """A parsed job.  ``sources``/``targets``: motion specs with absolute
    paths (``/x/Fox.glb#Walk``), in a stable order; ``maps``: ``"suggest"``,
    a map path or template, or ``{target spec: map}``; ``transitions``:
    ``(a spec, b spec, map or None)``; ``size``: ``(W, H)``."""
    out: Path
    sources: list
    targets: list
    maps: object = "suggest"
    outputs: tuple = ("bvh", "sheet")
    transitions: list = field(default_factory=list)
    golden: Path | None = None
    size: tuple = (320, 180)
    mp4_fps: float | None = None
    units: str = "auto"
    up: str = "auto"
    align_pose: str | None = None
    sheet_frames: int = 12
    path: Path | None = None

    def map_for(self, source: str, target: str) -> str:
        """The map of a (source, target) pair: ``"suggest"`` or a path."""
        rule = self.maps
        if isinstance(rule, dict):
            rule = rule.get(target, "suggest")
        if rule == "suggest":
            return rule
        stem = lambda s: Path(s.split("#", 1)[0]).stem
        return str(rule).format(source=stem(source), target=stem(target))


def _line_of(text: str, key: str) -> int | None:
    m = re.search(rf'^\s*"?{re.escape(key)}"?\s*:', text, re.M)
    return text.count("\n", 0, m.start()) + 1 if m else None


def read_job(path) -> Job:
    """Read a job file (see the module docstring); InputError naming the file
    and line on anything malformed."""
    doc, text = read_job_doc(path)
    return job_from_dict(doc, Path(path).parent, Path(path), text)


def read_job_doc(path) -> tuple:
    """``(document, text)`` of a job file, YAML or JSON, not yet checked."""
    from ..io.textfile import parse_json, read_small_text
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no such job file")
    text = read_small_text(path, 16 << 20, "job file")
    if path.suffix.lower() not in (".yaml", ".yml"):
        return parse_json(text, path), text
    try:
        import yaml
    except ImportError:
        raise InputError(path, "a YAML job file needs PyYAML (pip install 'morphplayer[batch]'), "
                               "or write the job as JSON") from None
    try:
        return yaml.safe_load(text), text
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise InputError(path, f"not YAML: {getattr(e, 'problem', None) or e}",
                         mark.line + 1 if mark else None) from None


def _spec_list(value, base: Path, where, line, expand: bool = True) -> list:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise InputError(where, "must be a file spec or a list of them (strings)", line)
    out = []
    for v in value:
        file, sep, anim = v.partition("#")
        pattern = str(base / file)
        if expand and glob.has_magic(file):
            hits = sorted(glob.glob(pattern, recursive=True))
            if not hits:
                raise InputError(where, f"{v!r} matches no file", line)
            out += [str(Path(h).resolve()) + sep + anim for h in hits]
        else:
            if not Path(pattern).exists():
                raise InputError(where, f"{v!r}: no such file ({pattern})", line)
            out.append(str(Path(pattern).resolve()) + sep + anim)
    return list(dict.fromkeys(out))


def _map_rule(value, base: Path, where, line):
    if value is None or value == "suggest":
        return "suggest"
    if isinstance(value, str):
        return value if Path(value).is_absolute() else str(base / value)
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(v, str):
                raise InputError(where, f"map for {k!r} must be a path or 'suggest'", line)
            for t in _spec_list(k, base, where, line):
                out[t] = _map_rule(v, base, where, line)
        return out
    raise InputError(where, "map must be 'suggest', a path, a template or {target: map}", line)


def job_from_dict(doc, base, path=None, text: str = "") -> Job:
    """A :class:`Job` from a parsed document; relative paths resolve against
    ``base``; ``path``/``text`` (the job file) name errors and their lines."""
    from ..commands.render import parse_size
    where = path if path is not None else "morphplayer batch"
    at = lambda key: where if path is not None else FLAGS.get(key, where)   # no file: name the flag
    base = Path(base)
    if not isinstance(doc, dict):
        raise InputError(where, "a job is a mapping of keys (out, sources, targets, ...)")
    unknown = sorted(set(doc) - KEYS)
    if unknown:
        raise InputError(where, f"unknown key {unknown[0]!r} (known: {', '.join(sorted(KEYS))})",
                         _line_of(text, unknown[0]))
    ln = lambda k: _line_of(text, k)
    if not doc.get("out"):
        raise InputError(where, "no output folder: give 'out' (or -o)", None)
    outputs = doc.get("outputs", ["bvh", "sheet"])
    if isinstance(outputs, str):
        outputs = [o.strip() for o in outputs.split(",") if o.strip()]
    bad = [o for o in outputs if o not in OUTPUT_KINDS] if isinstance(outputs, list) else [outputs]
    if bad or not outputs:
        raise InputError(where, f"outputs must be some of {', '.join(OUTPUT_KINDS)}, not {bad or outputs}",
                         ln("outputs"))
    sources = _spec_list(doc.get("sources", []), base, at("sources"), ln("sources")) if doc.get("sources") else []
    targets = _spec_list(doc.get("targets", []), base, at("targets"), ln("targets")) if doc.get("targets") else []
    if bool(sources) != bool(targets):
        raise InputError(where, "give both sources and targets (or neither, with transitions only)",
                         ln("sources") or ln("targets"))
    trans = []
    for t in doc.get("transitions") or []:
        if not (isinstance(t, dict) and set(t) <= {"a", "b", "map"} and "a" in t and "b" in t):
            raise InputError(where, "each transition is {a: CLIP, b: CLIP[, map: MAP|suggest]}",
                             ln("transitions"))
        a, = _spec_list(t["a"], base, at("transitions"), ln("transitions"), expand=False)
        b, = _spec_list(t["b"], base, at("transitions"), ln("transitions"), expand=False)
        trans.append((a, b, None if "map" not in t else _map_rule(t["map"], base, at("transitions"), ln("transitions"))))
    if not sources and not trans:
        raise InputError(where, "nothing to do: no sources/targets and no transitions", None)
    try:
        size = parse_size(str(doc.get("size", "320x180")))
    except InputError as e:
        raise InputError(at("size"), e.message if path is None else f"size: {e.message}", ln("size")) from None
    fps = doc.get("mp4_fps")
    if fps is not None and not (isinstance(fps, (int, float)) and 0 < fps <= 1000):
        raise InputError(at("mp4_fps"), f"mp4_fps must be a number in (0, 1000], not {fps!r}", ln("mp4_fps"))
    sf = doc.get("sheet_frames", 12)
    if not (isinstance(sf, int) and 1 <= sf <= 64):
        raise InputError(where, f"sheet_frames must be a whole number 1..64, not {sf!r}", ln("sheet_frames"))
    golden = doc.get("golden")
    if golden is not None:
        golden = (base / str(golden)).resolve()
        if not golden.is_dir():
            raise InputError(at("golden"), f"golden folder {golden} not found", ln("golden"))
    opts = {}
    for k in ("units", "up", "align_pose"):
        v = doc.get(k)
        if v is not None and not isinstance(v, (str, int)):
            raise InputError(at(k), f"must be a string such as 'auto' or 'cm,auto', not {v!r}", ln(k))
        opts[k] = None if v is None else str(v)
    return Job(out=(base / str(doc["out"])).resolve(), sources=sources, targets=targets,
               maps=_map_rule(doc.get("map"), base, at("map"), ln("map")), outputs=tuple(dict.fromkeys(outputs)),
               transitions=trans, golden=golden, size=size, mp4_fps=None if fps is None else float(fps),
               units=opts["units"] or "auto", up=opts["up"] or "auto", align_pose=opts["align_pose"],
               sheet_frames=sf, path=None if path is None else Path(path))

