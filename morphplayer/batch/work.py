"""The work of one task, on the code paths the commands use.

A retarget task runs :func:`~morphplayer.io.retarget_run.retarget_loaded`
(what ``morphplayer retarget`` runs) on characters from the worker's cache
and writes, in its folder ``OUT/<id>/``: ``retarget.bvh`` (the target
skeleton exactly, the clip's frames), ``retarget.glb`` (the target's glTF
plus the clip), ``contact_sheet.png`` (the target's skinned mesh, or its
skeleton, at evenly spaced times), ``clip.mp4`` (the whole clip), and
``map.json`` when the map was suggested.  A transition task runs
``morphplayer transition`` itself: ``transition.bvh`` and
``transition.report.json`` (DESIGN.md), plus its sheet.

Golden comparison (``golden: DIR``, e.g. an earlier batch's output): the
sheet is compared with ``DIR/<id>/contact_sheet.png`` by the tolerances of
``render --golden`` (a ``contact_sheet.diff.png`` is written where it
differs), the BVH with ``DIR/<id>/<name>.bvh`` by world joint positions
(largest difference at most 1e-4 of the figure's size; the files hold 6
decimals).  Every file is written atomically.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..errors import InputError, output_folder

__all__ = ["run_retarget", "run_transition", "compare_golden", "suggested_map", "BVH_TOL"]

BVH_TOL = 1e-4   # of the figure's size; 6-decimal BVH text rounds at ~1e-6 of it
SHEET = "contact_sheet.png"


def _opts(task):
    from ..commands.character_options import check_align, per_input
    o = task.options
    return (per_input(o["units"], 2, "units"), per_input(o["up"], 2, "up"),
            check_align(per_input(o["align_pose"], 2, "align_pose")))


def suggested_map(src, tgt, a, b, for_morph: bool):
    """The suggested map of ``src`` onto ``tgt`` (what ``map suggest`` writes), as a Mapping."""
    from ..core.correspondence import Mapping
    from ..core.suggest import suggest_mapping
    pairs = suggest_mapping(src.skeleton, tgt.skeleton, source_motion=src, target_motion=tgt, for_morph=for_morph)
    if not pairs:
        raise InputError(b.split("#")[0], f"map suggest: no joint of {Path(a.split('#')[0]).name} found a partner")
    return Mapping(tuple((p.source, p.target) for p in pairs), source=a, target=b,
                   confidence=tuple(p.confidence for p in pairs))


def _write_map(folder: Path, mapping, written) -> Path:
    from ..io.mapfile import write_mapfile
    p = folder / "map.json"
    write_mapfile(p, mapping)
    written.append(p)
    return p


def run_retarget(state, task, written: list):
    """Retarget ``task.a`` onto ``task.b``; appends each file written to
    ``written``; returns ``(golden result or None, notes)``."""
    from ..io.retarget_run import morph_pair, retarget_loaded, target_limits_for, target_slots
    from ..io.bvh import write_bvh
    from ..io.load import split_spec
    from ..io.mapfile import read_mapfile
    units, ups, aligns = _opts(task)
    src, src_asset, _, _ = state.load(task.a, units[0], ups[0])
    tgt, asset, tgt_place, mesh = state.load(task.b, units[1], ups[1])
    folder = output_folder(task.folder)
    if task.map == "suggest":
        mapping = suggested_map(src, tgt, task.a, task.b, for_morph=False)
        _write_map(folder, mapping, written)
    else:
        mapping = read_mapfile(task.map)
    # the command's defaults: joint limits on, from the target's own clips and the map
    limits = target_limits_for(None if task.map == "suggest" else task.map, tgt, asset, tgt_place)
    done = retarget_loaded(src, tgt, tgt_place, mapping, aligns, (task.a, task.b), map_name=task.map,
                           limits=limits, morph=morph_pair(src_asset, asset))
    if "bvh" in task.outputs:
        p = folder / "retarget.bvh"
        write_bvh(p, done.motion)
        written.append(p)
    if "glb" in task.outputs:
        from ..io.gltf_append import append_animation
        p = folder / "retarget.glb"
        append_animation(split_spec(task.b)[0], p, done.motion, asset.joint_nodes, src.name or "retargeted",
                         morph_slots=target_slots(asset))
        written.append(p)
    if "sheet" in task.outputs or "mp4" in task.outputs:
        from .sheet import motion_scene
        _draw(state, task, motion_scene(split_spec(task.b)[0], done.canonical, mesh), folder, written)
    return compare_golden(task, folder, written), done.notes


def _draw(state, task, scene, folder: Path, written: list) -> None:
    from .sheet import render_sheet
    o = task.options
    size = tuple(o["size"])
    ctx = state.context()
    with ctx:   # current on this thread (Dask may move a worker's tasks between threads)
        if "sheet" in task.outputs:
            render_sheet(ctx, scene, folder / SHEET, size, o["sheet_frames"])
            written.append(folder / SHEET)
        if "mp4" in task.outputs:
            from ..player.clip_session import ClipSession
            from ..render.capture import render_scene
            from ..render.scene import place_characters
            p = folder / "clip.mp4"
            render_scene(ClipSession(scene, place_characters), p, size=size, fps=o["mp4_fps"], progress=False, contact_sheet=False, ctx=ctx)
            written.append(p)


def run_transition(state, task, written: list):
    """Morph ``task.a`` into ``task.b`` through ``morphplayer transition``."""
    from ..commands import transition
    from ..player.clip_session import load_clip_scene
    from ..render.scene import place_characters
    units, ups, _ = _opts(task)
    folder = output_folder(task.folder)
    map_path = task.map
    if map_path == "suggest":
        ma = state.load(task.a, units[0], ups[0])[0]
        mb = state.load(task.b, units[1], ups[1])[0]
        map_path = str(_write_map(folder, suggested_map(ma, mb, task.a, task.b, for_morph=True), written))
    out = folder / "transition.bvh"
    o = task.options
    argv = ["transition", task.a, task.b, "--map", map_path, "-o", str(out), "--quiet",
            "--units", o["units"], "--up", o["up"]] + (["--align-pose", o["align_pose"]] if o["align_pose"] else [])
    parser = argparse.ArgumentParser(prog="morphplayer")
    transition.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    args.func(args)
    written += [out, out.with_name("transition.report.json")]
    if "sheet" in task.outputs:
        _draw(state, task, load_clip_scene(str(out), place_characters), folder, written)
    return compare_golden(task, folder, written), []


def _bvh_difference(new: Path, old: Path) -> str | None:
    """None when the two BVH files pose the same figure within
    :data:`BVH_TOL`, else why not."""
    from ..core.fk import fk
    from ..io.bvh import read_bvh
    a, b = read_bvh(new), read_bvh(old)
    if a.skeleton.names != b.skeleton.names:
        return f"{new.name}: joints differ from the golden's"
    if a.num_frames != b.num_frames:
        return f"{new.name}: {a.num_frames} frames, the golden has {b.num_frames}"
    pa = fk(a.skeleton, a.local_rot, a.root_pos, a.local_pos)[1]
    pb = fk(b.skeleton, b.local_rot, b.root_pos, b.local_pos)[1]
    err = float(np.abs(pa - pb).max()) / max(b.skeleton.size(), 1e-12)
    if err > BVH_TOL:
        return f"{new.name}: joints move up to {err:.2e} of the figure's size from the golden's (limit {BVH_TOL:g})"
    return None


def compare_golden(task, folder: Path, written: list):
    """``{"ok", "checked", "message"}`` against ``task.golden``, or None."""
    if task.golden is None:
        return None
    from ..render import golden as gold
    g = Path(task.golden)
    problems, checked = [], 0
    for p in [Path(p) for p in written]:
        ref = g / p.name
        if p.suffix == ".bvh":
            checked += 1
            why = "no golden " + str(ref) if not ref.exists() else _bvh_difference(p, ref)
        elif p.name == SHEET:
            checked += 1
            if not ref.exists():
                why = f"no golden {ref}"
            else:
                img, exp = gold.load_png(p), gold.load_png(ref)
                c = gold.compare_images(img, exp)
                why = None if c.ok else f"{p.name}: {c.message}"
                if not c.ok:
                    d = folder / "contact_sheet.diff.png"
                    if img.shape == exp.shape:
                        gold.save_png(d, gold.diff_image(img, exp), 1)
                        written.append(d)
        else:
            continue
        if why:
            problems.append(why)
    return {"ok": not problems, "checked": checked, "message": "; ".join(problems) or None}
