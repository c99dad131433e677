"""The package's import structure (docs/DESIGN.md, "Layers"), read from the
source with `ast`: every import counts, those inside functions (and under
`if TYPE_CHECKING:`) included, and relative imports are resolved against the
importing module.

- no import cycles among `morphplayer.*` modules;
- the layer rule: `core/` imports nothing from io/player/render/ui/commands/
  cli and no GL, window or UI library; `render/` imports nothing from
  ui/player/commands/cli; `io/` nothing from player and up, `player/` nothing
  from render and up, neither a GL library;
- no private name (one leading underscore) of one module used by another
  module: neither `from X import _name` nor `X._name`;
- no source file (a module, a shader) over ~500 lines: one job per file;
- the UI sets no attribute on a session from outside (it calls the
  session's intents; what it keeps per session is `ui/state.py`'s), and
  `ui/scene_io.py` only opens (no query of the protocol, no drawing).

Python runs a package's `__init__` before any module in it: that implicit
edge is not counted (else every package that re-exports its modules would be
a cycle), an explicit import of a package is.
"""
from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "morphplayer"
GUI_LIBS = {"moderngl", "glfw", "imgui", "imgui_bundle", "OpenGL", "pyglet"}


@dataclass(frozen=True)
class Use:
    """One import (or private attribute use) found in a module's source."""
    src: str          # importing module, dotted
    line: int
    target: str       # the morphplayer module it reaches ("" for outside ones)
    top: str          # first component of the imported name (for libraries)
    name: str | None  # imported or accessed name, when one is


def _modules() -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (file, is a package `__init__`)."""
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        parts = list(p.relative_to(PKG.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (p, is_pkg)
    return out


MODULES = _modules()


def _owner(dotted: str) -> str:
    """The longest known module that `dotted` names or lies in ("" if none)."""
    while dotted and dotted not in MODULES:
        dotted = dotted.rpartition(".")[0]
    return dotted


def _dotted(node: ast.AST) -> str | None:
    """`a.b.c` of a Name/Attribute chain, else None."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    parts.append(node.id)
    return ".".join(reversed(parts))


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _uses(mod: str, source: str | None = None, is_pkg: bool = False) -> list[Use]:
    """Imports of `mod` and its `module._name` accesses (``source``: its text,
    default the file's)."""
    if source is None:
        path, is_pkg = MODULES[mod]
        source = path.read_text(encoding="utf-8")
    tree = ast.parse(source, mod)
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    uses: list[Use] = []
    bound: dict[str, str] = {}    # local name -> morphplayer module it is bound to
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                target = _owner(a.name) if a.name.split(".")[0] == "morphplayer" else ""
                uses.append(Use(mod, node.lineno, target, a.name.split(".")[0], None))
                if target:   # `import a.b` binds `a`; `import a.b as c` binds c to a.b
                    if a.asname:
                        bound[a.asname] = a.name
                    else:
                        bound["morphplayer"] = "morphplayer"
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                stem = base[:len(base) - (node.level - 1)]
                full = ".".join(stem + ([node.module] if node.module else []))
            else:
                full = node.module or ""
            top = full.split(".")[0]
            for a in node.names:
                if top != "morphplayer":
                    uses.append(Use(mod, node.lineno, "", top, a.name))
                    continue
                sub = f"{full}.{a.name}"
                if sub in MODULES:          # `from pkg import module`
                    uses.append(Use(mod, node.lineno, sub, top, None))
                    bound[a.asname or a.name] = sub
                else:
                    uses.append(Use(mod, node.lineno, _owner(full), top, a.name))
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            chain = _dotted(node.value)
            if chain is None:
                continue
            head, _, rest = chain.partition(".")
            if head not in bound:
                continue
            full = ".".join(filter(None, [bound[head], rest]))
            if full in MODULES:
                uses.append(Use(mod, node.lineno, full, "morphplayer", node.attr))
    return uses


USES = {m: _uses(m) for m in MODULES}


def _graph() -> dict[str, set[str]]:
    return {m: {u.target for u in us if u.target and u.target != m} for m, us in USES.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _where(comp: list[str]) -> str:
    inside = set(comp)
    lines = [f"{u.src}:{u.line} -> {u.target}" for m in comp for u in USES[m]
             if u.target in inside and u.target != m]
    return "cycle " + " <-> ".join(comp) + "\n    " + "\n    ".join(sorted(set(lines)))


def test_checker_sees_every_module_and_resolves_relative_imports():
    assert "morphplayer.core.fk" in MODULES and "morphplayer.render" in MODULES
    # core/__init__ re-exports with relative imports: they must resolve to the submodules
    assert {"morphplayer.core.skeleton", "morphplayer.core.fk"} <= _graph()["morphplayer.core"]


def test_cycle_finder_finds_a_known_cycle():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(g) == [["a", "b", "c"]]


def test_checker_sees_imports_in_functions_and_private_uses():
    src = """
from ...render.scene import _place, Scene
import morphplayer.core.composite
from morphplayer.core import alignment as al

def f():
    from ...io import scene
    al._qmul1(1, 2)
    morphplayer.core.composite._rot(1, 2)
    return scene._line_of, al.__doc__
"""
    uses = _uses("morphplayer.ui.panels.x", src)
    assert {u.target for u in uses} == {"morphplayer.render.scene", "morphplayer.core.composite",
                                        "morphplayer.core.alignment", "morphplayer.io.scene"}
    private = {(u.target, u.name) for u in uses if u.name and _private(u.name)}
    assert private == {("morphplayer.render.scene", "_place"), ("morphplayer.core.alignment", "_qmul1"),
                       ("morphplayer.core.composite", "_rot"), ("morphplayer.io.scene", "_line_of")}


def test_no_import_cycles():
    found = _cycles(_graph())
    assert not found, "import cycles:\n" + "\n".join(_where(c) for c in found)


def _layer_breaks(layer: str, banned: tuple[str, ...], libs: set[str]) -> list[str]:
    out = []
    for m, us in USES.items():
        if m != layer and not m.startswith(layer + "."):
            continue
        for u in us:
            if any(u.target == b or u.target.startswith(b + ".") for b in banned):
                out.append(f"{m}:{u.line} imports {u.target}")
            elif not u.target and u.top in libs:
                out.append(f"{m}:{u.line} imports {u.top}")
    return out


def test_core_imports_no_upper_layer_and_no_gl():
    banned = tuple(f"morphplayer.{p}" for p in ("io", "player", "render", "ui", "commands", "cli"))
    bad = _layer_breaks("morphplayer.core", banned, GUI_LIBS)
    assert not bad, "\n".join(bad)


def test_render_imports_no_ui_player_or_commands():
    banned = tuple(f"morphplayer.{p}" for p in ("ui", "player", "commands", "cli"))
    bad = _layer_breaks("morphplayer.render", banned, set())
    assert not bad, "\n".join(bad)


def test_render_reads_no_file():
    # render/ draws; reading scenes and clips is io's, loading them the
    # player's (player.clip_session.load_clip_scene), so render/ imports no io
    bad = _layer_breaks("morphplayer.render", ("morphplayer.io",), set())
    assert not bad, "\n".join(bad)


def test_io_and_player_import_no_upper_layer_and_no_gl():
    # io reads and writes files for core; player is core + io (player/__init__)
    upper = ("render", "ui", "commands", "cli")
    bad = (_layer_breaks("morphplayer.io", tuple(f"morphplayer.{p}" for p in ("player",) + upper), GUI_LIBS)
           + _layer_breaks("morphplayer.player", tuple(f"morphplayer.{p}" for p in upper), GUI_LIBS))
    assert not bad, "\n".join(bad)


def test_no_private_name_imported_across_modules():
    bad = [f"{u.src}:{u.line} uses {u.target}.{u.name}" for us in USES.values() for u in us
           if u.target and u.target != u.src and u.name and _private(u.name)]
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


# --------------------------------------------------------------- file sizes
MAX_LINES = 500
ROOT = PKG.parent
# Files allowed over the limit while a split is under way (none now). Listed
# by name so the test fails once they are short enough and the exception has to go.
TOO_LONG_FOR_NOW: set = set()


def _source_files() -> list[Path]:
    return sorted(list(PKG.rglob("*.py")) + list((ROOT / "shaders").glob("*.glsl")))


def _lines(p: Path) -> int:
    return len(p.read_text(encoding="utf-8").splitlines())


def test_no_source_file_over_the_line_limit():
    long = {str(p.relative_to(ROOT)): n for p in _source_files() if (n := _lines(p)) > MAX_LINES}
    bad = {k: n for k, n in long.items() if k not in TOO_LONG_FOR_NOW}
    assert not bad, f"files over {MAX_LINES} lines (split them, one job each): {bad}"
    stale = sorted(TOO_LONG_FOR_NOW - set(long))
    assert not stale, f"no longer over {MAX_LINES} lines, drop them from TOO_LONG_FOR_NOW: {stale}"


def test_line_limit_sees_modules_and_shaders():
    files = {str(p.relative_to(ROOT)) for p in _source_files()}
    assert {"morphplayer/player/session.py", "shaders/skinned_vert.glsl", "shaders/skin_lbs.glsl"} <= files


# -------------------------------------------------- the UI and the session
SESSION_NAMES = {"session", "s", "new", "old"}


def _session_writes(source: str, name: str = "<src>") -> list[int]:
    """Lines where ``source`` assigns to an attribute (or an item of one) of
    a session: ``session.x = ...``, ``s.x[k] = ...``, ``self.app.session.x += ...``."""
    def is_session(node) -> bool:
        return (isinstance(node, ast.Name) and node.id in SESSION_NAMES) or \
            (isinstance(node, ast.Attribute) and node.attr == "session")

    def hit(t) -> bool:
        if isinstance(t, (ast.Tuple, ast.List)):
            return any(hit(e) for e in t.elts)
        while isinstance(t, ast.Subscript):
            t = t.value
        return isinstance(t, ast.Attribute) and is_session(t.value)

    out = []
    for node in ast.walk(ast.parse(source, name)):
        targets = node.targets if isinstance(node, ast.Assign) else \
            [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else []
        if any(hit(t) for t in targets):
            out.append(node.lineno)
    return out


def test_write_finder_sees_session_attribute_writes():
    src = "session.view = {}\ns.mesh_files['a'] = 1\nnew.speed, new.loop = 1, 2\n" \
          "self.app.session.x += 1\nself.session = s\nsession.seek(1)\nx.view = 1\n"
    assert _session_writes(src) == [1, 2, 3, 4]


def test_ui_sets_no_attribute_on_a_session():
    bad = [f"{p.relative_to(ROOT)}:{n}" for p in sorted((PKG / "ui").rglob("*.py"))
           for n in _session_writes(p.read_text(encoding="utf-8"), str(p))]
    assert not bad, "the UI writes session attributes (use an intent, or ui/state.py):\n" + "\n".join(bad)


def test_scene_io_only_opens():
    """ui/scene_io.py opens scenes and characters; the protocol's queries are
    player/protocol.py's, the frame to draw and the measures ui/state.py's."""
    tree = ast.parse((PKG / "ui" / "scene_io.py").read_text(encoding="utf-8"))
    defined = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef)) and not _private(n.name)}
    assert defined == {"load_session", "set_placement", "LoadedCharacter", "load_character", "set_character"}
    used_elsewhere = {u.name for us in USES.values() for u in us if u.target == "morphplayer.ui.scene_io" and u.name}
    assert used_elsewhere <= defined
