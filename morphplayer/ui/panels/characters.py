"""Characters: the scene file, the two characters, what is drawn.

- scene: open / save (a file field with the system dialog), or drop a
  ``.scene.json`` on the window;
- A and B: each one's motion and mesh (BVH / glTF, ``file.glb#Anim``),
  replaced by typing a path, the dialog, or dropping a file on the window
  (a motion dropped goes to B if A is set, a map file loads the map);
  loading runs in the background and a file that fails to load leaves the
  character as it was;
- skeleton trees and facts (joints, frames, fps, duration);
- units and up axis per character (``auto``: detected from the figure's
  size and the floor of its motion; the choice and why show beside it):
  changing them converts the file again into Y up, metres and rebuilds the
  morph, so the figures stand at their true relative size;
- show meshes / skeletons / both.
"""
from __future__ import annotations

from pathlib import Path

from imgui_bundle import imgui

from ...io.load import MOTION_SUFFIXES
from .. import scene_io, style
from ...player import protocol
from .base import Panel
from .files import FileField, display_path

MOTION_TYPES = MOTION_SUFFIXES



def character_spec(session, key: str) -> str | None:
    """The motion file (``file.glb#Anim``) character ``key`` came from, shown
    relative to the working folder; None where it is not known."""
    spec = session.specs.get(key)
    if spec is None:
        return None
    file, _, anim = str(spec).partition("#")
    shown = display_path(file) if Path(file).is_absolute() else file
    return f"{shown}#{anim}" if anim else shown

class CharactersPanel(Panel):
    title = "Characters"

    def __init__(self, app):
        super().__init__(app)
        self.scene_file = FileField(app, "scene", "Scenes (*.scene.json)", ["*.json"])
        self.char_files = {k: FileField(app, f"{k} motion", "Motions (" + " ".join("*" + s for s in MOTION_SUFFIXES) + ")",
                                        ["*" + s for s in MOTION_SUFFIXES]) for k in ("a", "b")}
        self._seen = None

    # ---------------------------------------------------------------- actions
    def open_scene_dialog(self) -> None:
        self.scene_file.browse("load")
        self.app.bring_to_front.add(self.title)

    def save_scene_dialog(self) -> None:
        self.scene_file.browse("save")
        self.app.bring_to_front.add(self.title)

    def open_scene(self, path) -> None:
        self.app.open_scene(path, background=True)

    def save_scene(self, path) -> None:
        self.app.save_scene(path)

    def load_character(self, key: str, spec: str) -> None:
        """Replace character ``key`` by the motion (and mesh) in ``spec``, loaded
        in the background; on failure the error shows and nothing changes."""
        s = self.session
        if s is None:
            self.app.report("open a scene first (or drop a scene file)")
            return
        app = self.app

        preview = not protocol.is_morph(s)

        def work(job):
            return scene_io.load_character(spec, for_preview=preview)

        def done(loaded):
            app.guarded(f"set {key.upper()}", self._replace, key, loaded)

        app.jobs.submit(f"load {Path(spec.split('#')[0]).name}", work, on_done=done,
                        on_error=lambda e: app.report(e, f"load {spec}"))

    def _replace(self, key, loaded) -> None:
        app = self.app
        new, suggested = scene_io.set_character(self.session, key, loaded)
        if new is self.session:                  # replaced in place (single clips)
            app.state.characters_changed()
        else:
            app.set_session(new, app.scene_path, keep_camera=True)
        app.mark_dirty()
        app.info(f"{key.upper()} is now {loaded.name}" +
                 ("; the map did not fit, so a suggested map replaces it (check it)" if suggested else ""))
        self._seen = None

    def dropped(self, paths) -> None:
        for p in paths:
            low = p.lower()
            if low.endswith(".scene.json"):
                self.open_scene(p)
            elif low.endswith(".json"):
                self.app.bring_to_front.add("Correspondence")
                self.app.panels["correspondence"].load_map(p)
            elif low.endswith(MOTION_TYPES):
                if self.session is None:
                    self.open_scene(p)            # a motion alone is a scene of one character
                else:
                    self.load_character("b", p)
            else:
                self.app.report(f"{p}: dropped file is not a scene, map, BVH or glTF file")

    # ---------------------------------------------------------------- draw
    def draw(self) -> None:
        if self.begin():
            self._draw()
        imgui.end()

    def _draw(self) -> None:
        app, s = self.app, self.session
        if self._seen is not s:
            self._seen = s
            if app.scene_path is not None:
                self.scene_file.path = display_path(app.scene_path)
            for k, f in self.char_files.items():
                f.path = character_spec(s, k) or "" if s is not None else ""
        imgui.text_disabled("Scene")
        self.scene_file.draw(load=self.open_scene, save=self.save_scene)
        if s is None:
            imgui.text_wrapped("Open a scene, or drop a .scene.json, BVH or glTF file on the window.")
            return
        st = app.renderer.settings
        imgui.text_disabled("Show")
        imgui.same_line()
        mode = 2 if (st.show_meshes and st.show_skeletons) else 1 if st.show_skeletons else 0
        for k, label in enumerate(("mesh", "skeleton", "both")):
            if imgui.radio_button(label, mode == k):
                st.show_meshes, st.show_skeletons = k in (0, 2), k in (1, 2)
            self.remember(f"show:{label}")
            imgui.same_line()
        imgui.new_line()
        for key, color in (("a", style.A_COLOR), ("b", style.B_COLOR)):
            info = protocol.character_info(s, key)
            imgui.separator()
            title = f"{key.upper()}: {info['name']}" if info else f"{key.upper()}: (none)"
            imgui.text_colored(imgui.ImVec4(*color), title)
            self.char_files[key].draw(load=lambda p, k=key: self.load_character(k, p))
            if info is None:
                continue
            imgui.text_disabled(f"{info['joints']} joints, {info['frames']} frames at {rate_text(info['fps'])} "
                                f"= {info['duration']:.2f} s" + (", skinned mesh" if info["mesh"] else ""))
            self._placement(key)
            if imgui.tree_node(f"skeleton##{key}"):
                self._tree(info["skeleton"])
                imgui.tree_pop()

    def _placement(self, key: str) -> None:
        """Units and up-axis combos of character ``key`` and what they resolved to."""
        p = protocol.placement_info(self.session, key)
        if p is None:
            return
        units, up = p["units"], p["up"]
        choices = list(protocol.UNIT_CHOICES)
        if units not in choices:              # a number from the scene file
            choices.append(units)
        w = 90 * self.app.scale
        imgui.set_next_item_width(w)
        changed_u, iu = imgui.combo(f"units##{key}", choices.index(units), [str(c) for c in choices])
        self.remember(f"units:{key}")
        imgui.same_line()
        imgui.set_next_item_width(w)
        ups = list(protocol.UP_CHOICES)
        changed_a, ia = imgui.combo(f"up##{key}", ups.index(up) if up in ups else 0, ups)
        self.remember(f"up:{key}")
        if changed_u or changed_a:
            self.set_placement(key, choices[iu], ups[ia])
        imgui.text_disabled(f"as {p['unit']}, {p['up_axis']} up (x{p['scale']:.4g} to metres)")
        if imgui.is_item_hovered():
            imgui.set_tooltip(p["summary"])

    def set_placement(self, key: str, units, up) -> bool:
        """Convert character ``key`` again with ``units`` / ``up`` (the morph is
        rebuilt and the figures re-placed); an error leaves it as it was."""
        app = self.app
        ok, _ = app.guarded(f"units of {key.upper()}", scene_io.set_placement, self.session, key, units, up)
        if ok:
            app.state.characters_changed()       # the panels follow (meshes, framing, the map's draft)
            app.mark_dirty()
            p = protocol.placement_info(self.session, key)
            app.info(f"{key.upper()}: {p['summary']}" if p else f"{key.upper()} converted")
        return ok

    def _tree(self, skel) -> None:
        kids = [[] for _ in range(skel.num_joints)]
        for j, p in enumerate(skel.parents.tolist()):
            if p >= 0:
                kids[p].append(j)

        def node(j):
            flags = imgui.TreeNodeFlags_.default_open | imgui.TreeNodeFlags_.span_avail_width
            if not kids[j]:
                flags |= imgui.TreeNodeFlags_.leaf | imgui.TreeNodeFlags_.no_tree_push_on_open
                imgui.tree_node_ex(skel.names[j], flags)
                return
            if imgui.tree_node_ex(skel.names[j], flags):
                for c in kids[j]:
                    node(c)
                imgui.tree_pop()
        for r in [j for j, p in enumerate(skel.parents.tolist()) if p < 0]:
            node(r)


def rate_text(fps: float) -> str:
    """``"120 fps"``, or ``"~30 fps"`` for a glTF clip's fitted rate (29.65)."""
    from ...core.motion import nominal_rate
    n = nominal_rate(fps)
    return f"{n:g} fps" if n == fps else f"~{n:g} fps"
