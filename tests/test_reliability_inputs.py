"""Input validation beyond the case file itself (tests/test_case.py covers keys, types and
ranges; tests/test_verification_mesh.py and tests/test_meshfile.py one test per mesh error).

Every error a user can meet here goes through ``unsgran check`` (or the loader behind it)
and must be one line that names the case file, the key, what was expected and the fix —
never a traceback.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from reliability_helpers import CASE, single_thread, write_case, write_slope_mesh

from unsgran.case import Case
from unsgran.cli import main
from unsgran.errors import CaseError
from unsgran.io.meshfile import read_mesh
from unsgran.mesh import build_mesh
from unsgran.runner import initial_thickness


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


def check(case: Path, capsys) -> str:
    """``unsgran check CASE``: must fail with exit 2 and a one-line message; returns it."""
    assert main(["check", str(case)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1, err
    return err


def edited(old: str, new: str) -> str:
    assert old in CASE
    return CASE.replace(old, new)


# -- files the case names -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        (
            'file = "slope.msh"',
            'file = "nope.msh"',
            ["[mesh] file", "nope.msh", "does not exist", "[mesh] build"],
        ),
        ('file = "slope.msh"', 'file = "."', ["[mesh] file", "is a folder"]),
        (
            "[release]",
            '[terrain]\ndem = "dem.asc"\n\n[release]',
            ["[terrain] dem", "dem.asc", "does not exist"],
        ),
        (
            'expression = "where((x - 0.25)**2 + (y - 0.2)**2 < 0.1**2, 0.03, 0.0)"',
            'raster = "h0.asc"',
            ["[release] raster", "h0.asc", "does not exist"],
        ),
        (
            'expression = "where((x - 0.25)**2 + (y - 0.2)**2 < 0.1**2, 0.03, 0.0)"',
            'polygon = "area.geojson"\npolygon_thickness = 1.0',
            ["[release] polygon", "area.geojson", "does not exist"],
        ),
        (
            "phi_bed = 25.0\nphi_int = 30.0",
            'model = "iverson-denlinger"\npreset = "paper-saturated"\npore_pressure_ratio = "lam.asc"',
            ["[material] pore_pressure_ratio", "lam.asc", "does not exist"],
        ),
    ],
    ids=["mesh", "mesh-is-folder", "dem", "release-raster", "release-polygon", "pore-raster"],
)
def test_missing_input_file_names_the_key_and_the_path(tmp_path, capsys, old, new, words):
    case = write_case(tmp_path, text=edited(old, new))
    err = check(case, capsys)
    for word in [str(case), "relative to the case file", *words]:
        assert word in err, (word, err)


def test_boundary_group_the_mesh_lacks(tmp_path, capsys):
    case = write_case(tmp_path, text=edited('east = "open"', 'eastt = "open"'))
    err = check(case, capsys)
    for word in [str(case), "[boundaries]", "'eastt'", "'west', 'east', 'south', 'north'", "physical groups"]:
        assert word in err, (word, err)


@pytest.mark.parametrize(
    ("build", "words"),
    [
        ('{ kind = "rectangle", lx = 1.0, ly = 0.4, size = -0.1 }', ["[mesh] build", "size"]),
        ('{ kind = "rectangle", lx = 1.0, ly = 0.4, siz = 0.1 }', ["[mesh] build", "siz"]),
        ('{ kind = "rectangle", lx = [1.0], ly = 0.4, size = 0.1 }', ["[mesh] build.lx", "a number"]),
        ('{ kind = "hexagon" }', ["[mesh] build.kind", "'hexagon'", "rectangle"]),
    ],
    ids=["bad-value", "unknown-argument", "not-a-scalar", "unknown-kind"],
)
def test_bad_mesh_build(tmp_path, capsys, build, words):
    build = build.replace("{", "{{").replace("}", "}}")  # write_case formats the text
    case = write_case(tmp_path, text=edited('file = "slope.msh"', f'file = "built.msh"\nbuild = {build}'))
    err = check(case, capsys)
    for word in [str(case), *words]:
        assert word in err, (word, err)


def test_unreadable_mesh_file_is_one_line(tmp_path, capsys):
    """One MeshError through the CLI (each mesh error class has its own test elsewhere)."""
    case = write_case(tmp_path)
    (tmp_path / "slope.msh").write_text("$MeshFormat\nthis is not gmsh\n")
    err = check(case, capsys)
    assert "cannot read mesh file" in err and "slope.msh" in err


def test_run_without_case_or_resume(capsys):
    assert main(["run"]) == 2
    assert "--resume DIR" in capsys.readouterr().err


# -- numbers the loader must not choke on ---------------------------------------------------


@pytest.mark.parametrize(
    ("section", "key", "value", "words"),
    [
        ("time", "end", 10**400, ["[time] end", "at most 2^63"]),
        ("time", "end", float("nan"), ["[time] end", "> 0"]),
        ("numerics", "cfl", float("inf"), ["[numerics] cfl", "(0, 1]"]),
        ("material", "phi_bed", float("nan"), ["[material] phi_bed", "[0, 90)"]),
        ("output", "checkpoint_interval", -1.0, ["[output] checkpoint_interval", ">= 0"]),
    ],
)
def test_extreme_numbers(section, key, value, words):
    data = {
        "mesh": {"file": "m.msh"},
        "release": {"expression": "0.01"},
        "material": {"phi_bed": 30.0},
        "time": {"end": 1.0, "output_interval": 0.5},
    }
    data.setdefault(section, {})[key] = value
    with pytest.raises(CaseError) as err:
        Case.from_dict(data, source="case.toml")
    for word in ["case.toml", *words]:
        assert word in str(err.value), (word, str(err.value))


def test_too_many_outputs():
    data = {
        "mesh": {"file": "m.msh"},
        "release": {"expression": "0.01"},
        "material": {"phi_bed": 30.0},
        "time": {"end": 1e9, "output_interval": 1e-3},
    }
    with pytest.raises(CaseError, match=r"case.toml: \[time\] end / output_interval = 1e\+12 outputs"):
        Case.from_dict(data, source="case.toml")


# -- release formulas -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def slope_mesh(tmp_path_factory):
    path = write_slope_mesh(tmp_path_factory.mktemp("mesh") / "slope.msh", nx=5, ny=2)
    return build_mesh(read_mesh(path))


@pytest.mark.parametrize(
    ("expr", "words"),
    [
        ("0.03 * (1 - x", ["cannot parse"]),
        ("h0 * x", ["unknown name 'h0'", "available"]),
        ("x.real", ["Attribute is not allowed"]),
        ("__import__('os')", ["only the functions"]),
        ("'a' * 3", ["'a'", "is not a number"]),
        ("1 / 0", ["cannot evaluate", "ZeroDivisionError"]),
        ("minimum(x)", ["cannot evaluate", "TypeError"]),
        ("0.1 if x > 0.5 else 0.0", ["cannot evaluate", "use where(condition, a, b)"]),
        ("10**10**10", ["cannot evaluate", "OverflowError"]),
        ("sqrt(x - 2)", ["NaN or infinite"]),
        ("-" * 5000 + "x", ["nested too deeply"]),
        ("x + " * 3000 + "x", ["at most 10000"]),
    ],
)
def test_bad_release_formula(slope_mesh, expr, words):
    case = Case.from_dict(
        {
            "mesh": {"file": "slope.msh"},
            "release": {"expression": expr},
            "material": {"phi_bed": 30.0},
            "time": {"end": 1.0, "output_interval": 0.5},
        },
        source="case.toml",
    )
    with pytest.raises(CaseError) as err:
        initial_thickness(case, slope_mesh)
    message = str(err.value)
    assert message.startswith("case.toml: [release] expression: "), message
    for word in words:
        assert word in message, (word, message)


def test_the_errors_page_covers_every_error_type():
    """docs/errors.md lists what users can meet: every error class and exit code."""
    import unsgran.errors as errors

    page = (Path(__file__).parents[1] / "docs" / "errors.md").read_text()
    classes = [n for n, c in vars(errors).items() if isinstance(c, type) and issubclass(c, BaseException)]
    for name in [*classes, "130 / 143", "unsgran check", "--resume"]:
        if name != "UnsgranError":
            assert name in page, name
