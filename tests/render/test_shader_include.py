"""render/shaders.py's ``#include "file.glsl"``: expanded recursively, framed
by ``#line`` directives; a missing file or an include cycle refused with the
including file and line.  The joint fetch of linear blend skinning is one
file (``shaders/skin_lbs.glsl``) that both skinning shaders include."""
from __future__ import annotations

import re

import pytest

from morphplayer.render.shaders import ShaderIncludeError, expand, load_shader, source
from morphplayer.resources import shader_dir


def _write(folder, **files):
    for name, text in files.items():
        (folder / f"{name}.glsl").write_text(text)


def test_includes_expand_recursively_with_line_directives(tmp_path):
    _write(tmp_path, main='float a;\n#include "mid.glsl"\nfloat z;\n',
           mid='float b;\n  #include "leaf.glsl"  // why\nfloat c;\n', leaf="float d;\n")
    got = expand("main", tmp_path).splitlines()
    assert got == ["float a;", "#line 1 1", "float b;", "#line 1 2", "float d;", "#line 3 1", "float c;",
                   "#line 3 0", "float z;"]


def test_the_same_file_twice_keeps_its_source_number(tmp_path):
    _write(tmp_path, main='#include "x.glsl"\n#include "x.glsl"\n', x="float x;\n")
    assert expand("main", tmp_path).splitlines() == ["#line 1 1", "float x;", "#line 2 0",
                                                     "#line 1 1", "float x;", "#line 3 0"]


def test_a_missing_include_names_the_file_and_line(tmp_path):
    _write(tmp_path, main='float a;\n\n#include "nope.glsl"\n')
    with pytest.raises(ShaderIncludeError, match=r'^main\.glsl:3: #include "nope\.glsl": no such shader file'):
        expand("main", tmp_path)


@pytest.mark.parametrize("files, msg", [
    ({"main": '#include "main.glsl"\n'}, r'main\.glsl:1: #include "main\.glsl" includes itself '
                                         r'\(main\.glsl -> main\.glsl\)'),
    ({"main": 'float a;\n#include "b.glsl"\n', "b": '#include "c.glsl"\n', "c": '\n#include "b.glsl"\n'},
     r'c\.glsl:2: #include "b\.glsl" includes itself \(main\.glsl -> b\.glsl -> c\.glsl -> b\.glsl\)'),
])
def test_an_include_cycle_is_refused(tmp_path, files, msg):
    _write(tmp_path, **files)
    with pytest.raises(ShaderIncludeError, match=msg):
        expand("main", tmp_path)


def test_the_skinning_fetch_is_written_once():
    """Only skin_lbs.glsl defines joint_matrix / cofactor for linear blend
    skinning; skinned_vert and surface_vert get it by include."""
    defines = re.compile(r"^\s*mat4\s+joint_matrix\s*\(", re.M)
    owners = sorted(p.stem for p in shader_dir().glob("*.glsl") if defines.search(p.read_text()))
    assert owners == ["skin_lbs"]
    for name in ("skinned_vert", "surface_vert"):
        assert '#include "skin_lbs.glsl"' in load_shader(name)
        text = source(name)
        # none left, not even in a comment: moderngl's program() would try its own includes on it
        assert len(defines.findall(text)) == 1 and "#include" not in text
