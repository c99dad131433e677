"""Packaging: the wheel carries every module, shader and built-in asset, and a
non-editable install runs ``morphplayer demo`` from outside the checkout.

The wheel is built offline (``pip wheel --no-build-isolation --no-index``
with this environment's setuptools) from a scratch copy of the checkout, so no
``build/`` folder is left in (or read from) the tree.  It is installed into a
fresh venv without pip (the running pip targets it with ``--python``) that sees
this environment's site-packages through a ``.pth`` line: the dependencies
come without the network, while ``morphplayer`` itself can only come from the
wheel (the editable install's finder lives in a ``.pth`` file, and ``.pth``
files of an added path are not run).
"""
from __future__ import annotations

import os
import re
import shutil
import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "morphplayer"
DATA_PACKAGES = {"morphplayer.shaders": "shaders", "morphplayer.assets": "assets"}
# Build products and local state that a wheel build must neither see nor leave.
SCRATCH = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info", "__pycache__",
                                 "*.pyc", ".pytest_cache", "_failures", "out", "morphplayer-demo")


def _code_packages() -> set[str]:
    return {".".join(p.parent.relative_to(ROOT).parts) for p in PKG.rglob("__init__.py")
            if "__pycache__" not in p.parts}


def test_pyproject_lists_every_package_and_maps_the_data_folders():
    """The package list is explicit (the data folders are mapped from outside
    morphplayer/), so a new code package must be added to it."""
    tomllib = pytest.importorskip("tomllib", reason="reading pyproject.toml needs Python 3.11's tomllib")
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert set(tool["packages"]) == _code_packages() | set(DATA_PACKAGES)
    assert tool["package-dir"] == DATA_PACKAGES
    for folder in DATA_PACKAGES.values():
        assert (ROOT / folder).is_dir() and not (PKG / folder).exists(), folder


def test_checkout_resources_are_the_top_level_folders():
    from morphplayer.render.shaders import load_shader
    from morphplayer.resources import asset_path, assets_dir, shader_dir
    assert shader_dir() == ROOT / "shaders"
    assert assets_dir() == ROOT / "assets"
    assert asset_path("demo.scene.json").is_file()
    names = sorted(p.stem for p in shader_dir().glob("*.glsl"))
    assert {"imgui_vert", "imgui_frag", "skinned_vert", "solid_frag"} <= set(names)
    for n in names:
        assert "#version" not in load_shader(n), f"{n}.glsl: the version line is added by shaders.source"


def test_a_stale_package_folder_does_not_hide_the_checkout(tmp_path, monkeypatch):
    """An old checkout keeps morphplayer/assets/__pycache__/ of the renamed
    generator package: only a folder with files is an installed copy."""
    from morphplayer import resources
    pkg = tmp_path / "morphplayer"
    (pkg / "assets" / "__pycache__").mkdir(parents=True)
    (tmp_path / "assets").mkdir()
    monkeypatch.setattr(resources, "PACKAGE_DIR", pkg)
    assert resources.assets_dir() == tmp_path / "assets"
    (pkg / "assets" / "demo.scene.json").write_text("{}")
    assert resources.assets_dir() == pkg / "assets"


def test_no_glsl_is_written_inline_in_python():
    """Every shader is a file in shaders/ (one loader, shipped as package data)."""
    glsl = re.compile(r"#version\s+\d{3}|\bvoid\s+main\s*\(")
    loader = PKG / "render" / "shaders.py"   # it writes the version line
    offenders = [str(p.relative_to(ROOT)) for p in PKG.rglob("*.py")
                 if p != loader and glsl.search(p.read_text(encoding="utf-8"))]
    assert offenders == []


def _can_build_offline() -> str | None:
    """Why this environment cannot build the wheel offline, or None."""
    try:
        import setuptools
    except ImportError:
        return "setuptools is not installed"
    major = int(setuptools.__version__.split(".")[0])
    if major < 77:   # the SPDX `license = "MIT"` string (and bdist_wheel without `wheel`)
        return (f"setuptools {setuptools.__version__} cannot build this pyproject.toml offline; "
                "pip install 'setuptools>=77' (the [test] extra does)")
    return None


def _site_dirs() -> list[str]:
    dirs = list(site.getsitepackages()) + [sysconfig.get_path("purelib"), sysconfig.get_path("platlib")]
    return list(dict.fromkeys(d for d in dirs if d and Path(d).is_dir()))


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    why = _can_build_offline()
    if why:
        pytest.skip(why)
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=SCRATCH)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation",
                        "--no-index", "-q", "-w", str(tmp / "dist")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    (whl,) = (tmp / "dist").glob("morphplayer-*.whl")
    return whl


def test_wheel_holds_every_module_shader_and_asset(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    want = {str(p.relative_to(ROOT)) for p in PKG.rglob("*.py") if "__pycache__" not in p.parts}
    for pkg, folder in DATA_PACKAGES.items():
        inside = pkg.replace(".", "/")
        want |= {f"{inside}/{p.relative_to(ROOT / folder).as_posix()}" for p in (ROOT / folder).rglob("*")
                 if p.is_file() and "__pycache__" not in p.parts}   # assets/scenes/ too
    assert want - names == set()


def test_installed_wheel_runs_the_demo_outside_the_checkout(wheel, tmp_path, gl_ctx):
    """The issue: a non-editable install's ``morphplayer demo`` could not find
    its scene.  Headless (no DISPLAY), it renders the capture."""
    pytest.importorskip("imageio_ffmpeg")
    venv = tmp_path / "venv"
    r = subprocess.run([sys._base_executable, "-m", "venv", "--without-pip", str(venv)],
                       capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        pytest.skip(f"cannot make a venv here: {r.stderr.strip()[-200:]}")
    py = venv / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                             capture_output=True, text=True, check=True).stdout.strip()
    Path(purelib, "morphplayer_test_deps.pth").write_text("\n".join(_site_dirs()) + "\n")
    r = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
                        "--no-index", str(wheel)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr

    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DISPLAY", "WAYLAND_DISPLAY")}
    where = subprocess.run([str(py), "-c", "import morphplayer.resources as r; "
                            "print(r.PACKAGE_DIR); print(r.shader_dir()); print(r.assets_dir())"],
                           cwd=run_dir, env=env, capture_output=True, text=True, check=True).stdout.split()
    installed = Path(purelib) / "morphplayer"
    assert [Path(p) for p in where] == [installed, installed / "shaders", installed / "assets"]

    r = subprocess.run([str(venv / "bin" / "morphplayer"), "demo", "-o", "capture", "--size", "160x90"],
                       cwd=run_dir, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    for name in ("demo.mp4", "demo.contact.png"):
        out = run_dir / "capture" / name
        assert out.is_file() and out.stat().st_size > 1000, name
    # The built-in scenes (assets/scenes/) came with it.
    r = subprocess.run([str(venv / "bin" / "morphplayer"), "demo", "--list"],
                       cwd=run_dir, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    listed = [line.split()[0] for line in r.stdout.splitlines()]
    assert {"dog-to-man", "dog-on-man", "shark-on-man"} <= set(listed)
