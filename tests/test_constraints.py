"""constraints.txt pins every dependency pyproject.toml names (core and the
test extra), exactly, at a version pyproject.toml allows -- so the CI venv
(`make test` installs with ``-c constraints.txt``) cannot silently fall back
to "whatever is latest" for a dependency added later."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NAME = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)")


def canonical(name: str) -> str:
    """PEP 503 normalised project name (``fast_simplification`` == ``fast-simplification``)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def declared() -> dict:
    """``{name: requirement string}`` of pyproject.toml's dependencies and test extra."""
    tomllib = pytest.importorskip("tomllib" if __import__("sys").version_info >= (3, 11) else "tomli")
    proj = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    reqs = list(proj["dependencies"]) + list(proj.get("optional-dependencies", {}).get("test", []))
    return {canonical(NAME.match(r).group(1)): r for r in reqs}


def pins() -> dict:
    out = {}
    for n, line in enumerate((ROOT / "constraints.txt").read_text(encoding="utf-8").splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        m = re.fullmatch(r"([A-Za-z0-9][A-Za-z0-9._-]*)==([A-Za-z0-9.+!_-]+)", line)
        assert m, f"constraints.txt:{n}: not an exact pin 'name==version': {line!r}"
        name = canonical(m.group(1))
        assert name not in out, f"constraints.txt:{n}: {name} pinned twice"
        out[name] = m.group(2)
    return out


def test_every_declared_dependency_is_pinned_exactly():
    p, d = pins(), declared()
    assert len(d) >= 10
    missing = sorted(set(d) - set(p))
    assert not missing, f"constraints.txt lacks {missing}: run `make constraints` (README, Development)"


def test_pins_satisfy_pyproject():
    """A pin pyproject.toml's own bounds refuse would make the CI venv unbuildable."""
    from packaging.requirements import Requirement   # pytest depends on packaging
    p = pins()
    for name, req in declared().items():
        spec = Requirement(req).specifier
        assert spec.contains(p[name], prereleases=True), f"{name}=={p[name]} is outside {req!r}"


def test_the_ci_venv_installs_with_the_constraints():
    make = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"pip install [^\n]*-c constraints\.txt[^\n]*-e '\.\[test\]'", make)
    assert re.search(r"^\$\(BIN\)/morphplayer: [^\n]*constraints\.txt", make, re.M)   # refreshed pins rebuild it
    assert "make test" in (ROOT / ".ci" / "run").read_text(encoding="utf-8")
