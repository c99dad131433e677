"""Saving a scene from the UI: the scene file (:func:`morphplayer.io.scene.format_scene`)
and the map beside it when it was edited (:func:`scene_files`, UI thread,
cheap), written atomically in order (:func:`write_files`, worker thread).
"""
from __future__ import annotations

from pathlib import Path

from ..player.protocol import align_info, character_info, is_morph, mapping, placement_info
from .transition_query import file_number, transition_file_settings


def scene_files(app, path) -> list:
    """``[(path, text)]`` to write for the scene at ``path``: the scene file
    (:func:`morphplayer.io.scene.format_scene`), and the map beside it when the
    map was edited (UI thread; cheap)."""
    from ..io.scene import CharacterSpec, SceneSpec, format_scene
    s = app.session
    path = Path(path)
    folder = path.parent
    stem = path.name[:-len(".json")] if path.name.endswith(".json") else path.name
    if stem.endswith(".scene"):
        stem = stem[:-len(".scene")]
    chars = {}
    files = []
    for key in ("a", "b"):
        if character_info(s, key) is None:
            continue
        spec, mesh = character_files(s, key)
        file, _, anim = str(spec).partition("#")
        c = CharacterSpec(key, Path(file), anim or None, None if mesh is None else Path(mesh))
        ch = s.character(key)
        if is_morph(s) and ch.name and ch.name not in ("a", "b", Path(file).stem):
            c.name = ch.name
        pl = placement_info(s, key)
        if pl is not None:
            c.units, c.up = pl["units"], pl["up"]
        al = align_info(s, key)
        if al is not None:
            c.align_pose = al["setting"]
        c.retarget = getattr(ch, "retarget", None)   # a preview figure playing a retargeted clip
        chars[key] = c
    map_path = None
    m = mapping(s)
    if m is not None:
        from ..io.mapfile import format_mapfile
        src = map_file(s)
        old = _map_on_disk(src) if src is not None else None
        same = old is not None and old.pairs == m.pairs and old.twist == m.twist
        if same:
            map_path = Path(src)
        else:
            map_path = folder / f"{stem}.map.json"
            files.append((map_path, format_mapfile(m)))
    cam = app.camera.to_dict()
    st = app.renderer.settings
    view = {"meshes": bool(st.show_meshes), "skeletons": bool(st.show_skeletons),
            "speed": file_number(s.speed), "loop": bool(s.loop)}
    scene = SceneSpec(path, chars, map_path, transition_file_settings(s) or {},
                      {"yaw": round(cam["yaw"], 3), "pitch": round(cam["pitch"], 3),
                       "fov": round(cam["fov"], 3), "follow": cam["follow"]},
                      sections={"view": view},
                      morph=getattr(app.panels.get("viewport"), "morph", None))   # the View > Morph choice
    files.append((path, format_scene(scene)))
    return files


_MAP_CACHE: dict = {}


def _map_on_disk(path):
    """The map file at ``path`` as read (cached by size and mtime: autosave asks
    every few seconds and must not reread it), or None if unreadable."""
    from ..io.mapfile import read_mapfile
    try:
        st = Path(path).stat()
    except OSError:
        return None
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _MAP_CACHE:
        try:
            _MAP_CACHE.clear()
            _MAP_CACHE[key] = read_mapfile(path)
        except Exception:  # noqa: BLE001 - an unreadable file is not the same map
            return None
    return _MAP_CACHE[key]


def write_files(files) -> list:
    """Write each ``(path, text)`` atomically, in order (the map before the
    scene that names it); worker thread."""
    from ..errors import atomic_write
    for p, text in files:
        with atomic_write(p, "w") as f:
            f.write(text)
    return [p for p, _ in files]


def character_files(session, key):
    """``(motion spec, mesh path or None)`` of character ``key``, absolute."""
    if not is_morph(session):
        spec = session.specs[key]
        base = Path(session.path).parent
        file, _, anim = spec.partition("#")
        p = Path(file) if Path(file).is_absolute() else base / file
        mesh = session.mesh_files.get(key)
        return (f"{p}#{anim}" if anim else str(p)), mesh
    return str(session.specs[key]), session.mesh_files.get(key)


def map_file(session):
    m = mapping(session)
    return getattr(m, "path", None) if m is not None else None
