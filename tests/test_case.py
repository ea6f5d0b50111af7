"""Case files: every bad input is a CaseError naming the key; the resolved case round-trips."""

from __future__ import annotations

import math
import tomllib
import warnings
from pathlib import Path

import pytest

from unsgran.case import Case, schema_markdown
from unsgran.errors import CaseError

BASE = {
    "mesh": {"file": "m.msh"},
    "release": {"expression": "0.01"},
    "material": {"phi_bed": 30.0},
    "time": {"end": 1.0, "output_interval": 0.5},
}


def case_with(section: str, **keys) -> dict:
    data = {k: dict(v) for k, v in BASE.items()}
    data.setdefault(section, {}).update(keys)
    return data


@pytest.mark.parametrize(
    ("data", "words"),
    [
        ({**BASE, "materials": {}}, ["unknown section", "materials"]),
        (case_with("material", phi_bedd=3.0), ["unknown key", "phi_bedd", "[material]"]),
        (case_with("material", phi_bed="30"), ["phi_bed", "str", "expected int or float"]),
        (case_with("material", phi_bed=90.0), ["phi_bed", "[0, 90)"]),
        (case_with("material", phi_bed=-1.0), ["phi_bed", "[0, 90)"]),
        (
            case_with("material", phi_bed=35.0, phi_int=30.0, earth_pressure="savage-hutter"),
            ["phi_int", ">= phi_bed"],
        ),
        (case_with("numerics", cfl=1.5), ["cfl", "(0, 1]"]),
        (case_with("numerics", cfl=0.0), ["cfl", "(0, 1]"]),
        (case_with("numerics", scheme="magic"), ["scheme", "wave-propagation"]),
        (case_with("numerics", riemann="roe"), ["riemann", "hllc"]),
        (case_with("time", end=0.0), ["end", "> 0"]),
        (case_with("time", end=-1.0), ["end", "> 0"]),
        (case_with("time", output_interval=2.0), ["output_interval", "exceeds end"]),
        (case_with("time", stop_at_rest="yes"), ["stop_at_rest", "bool"]),
        (case_with("boundaries", side="closed"), ["side", "'wall' or 'open'"]),
        (case_with("release", raster="r.asc"), ["exactly one of"]),
        ({k: v for k, v in BASE.items() if k != "time"}, ["[time] end is required"]),
        (case_with("material", fluid_density=1000.0), ["fluid_density", "'iverson-denlinger' only"]),
        (case_with("material", model="iverson-denlinger"), ["needs", "fluid_fraction", "preset"]),
        (case_with("material", model="granite"), ["model", "savage-hutter"]),
        (case_with("material", preset="paper-wet"), ["preset", "paper-saturated"]),
        (case_with("time", reference="yesterday"), ["[time] reference", "ISO 8601"]),
        (case_with("time", output_times=[0.2, 1.5]), ["output_times", "[1.5]", "after end"]),
        (case_with("time", output_times=[-1.0]), ["output_times", ">= 0"]),
        (case_with("output", variables=["speed"]), ["variables", 'includes "h"']),
        (case_with("output", variables=["h", "vorticity"]), ["variables", "velocity"]),
        (case_with("output", precision="half"), ["precision", "single"]),
        (case_with("output", raster_grid="dem-ish"), ["raster_grid", "mesh"]),
    ],
)
def test_bad_input_names_the_key(data, words):
    with pytest.raises(CaseError) as err:
        Case.from_dict(data, source="case.toml")
    message = str(err.value)
    assert "case.toml" in message
    for word in words:
        assert word in message, (word, message)


def test_missing_and_broken_files(tmp_path: Path):
    with pytest.raises(CaseError, match="does not exist"):
        Case.load(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[mesh\nfile = 1")
    with pytest.raises(CaseError, match="not valid TOML"):
        Case.load(bad)


def test_preset_fills_table_1_and_explicit_keys_win():
    data = case_with("material", model="iverson-denlinger", preset="paper-saturated", phi_bed=25.0)
    del data["material"]["phi_bed"]
    mat = Case.from_dict(data)["material"]
    assert (mat["phi_bed"], mat["phi_int"], mat["density"]) == (28.0, 42.0, 2000.0)
    assert (mat["fluid_viscosity"], mat["diffusivity"], mat["pore_pressure_ratio"]) == (0.1, 1e-4, 0.9)
    assert mat["pore_pressure_transport"] == "pressure"
    mat = Case.from_dict(
        case_with("material", model="iverson-denlinger", preset="paper-saturated", phi_bed=25.0)
    )["material"]
    assert mat["phi_bed"] == 25.0


def test_resolved_case_round_trips():
    case = Case.from_dict(case_with("boundaries", east="open", **{"odd-name": "wall"}))
    again = Case.from_dict(tomllib.loads(case.to_toml()))
    assert again.sections == case.sections
    assert case["numerics"]["scheme"] == "wave-propagation" and case["numerics"]["cfl"] == 0.9


def test_case_file_reference_is_up_to_date():
    doc = (Path(__file__).parents[1] / "docs" / "case-file.md").read_text()
    assert schema_markdown() in doc, "regenerate docs/case-file.md from unsgran.case.schema_markdown()"


def test_output_and_time_defaults():
    case = Case.from_dict(BASE)
    assert case["time"]["reference"] == "1970-01-01T00:00:00Z"
    assert "output_times" not in case["time"] and "variables" not in case["output"]
    assert case["output"]["precision"] == "single" and case["output"]["raster_grid"] == "mesh"


def test_output_times_replace_the_interval():
    from unsgran.runner import output_times

    case = Case.from_dict(case_with("time", output_times=[0.75, 0.25, 0.25]))
    assert output_times(case).tolist() == [0.0, 0.25, 0.75, 1.0]  # sorted, 0 and end added
    assert output_times(Case.from_dict(BASE)).tolist() == [0.0, 0.5, 1.0]


def test_internal_friction_for_a_dry_material_is_honoured_without_a_warning():
    """`[physics] internal_friction = true` switches the cross-slope internal friction on
    for a dry material (the paper's eqs. 3-4 with lambda = 0); without the key a dry
    material runs without it."""
    from unsgran.layout import PH_INT
    from unsgran.runner import model_of

    data = {
        "mesh": {"file": "m.msh"},
        "release": {"expression": "0.1"},
        "material": {"model": "savage-hutter", "phi_bed": 30.0, "phi_int": 35.0},
        "time": {"end": 1.0, "output_interval": 0.5},
        "physics": {"internal_friction": True},
    }
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        on = model_of(Case.from_dict(data))
        off = model_of(Case.from_dict(dict(data, physics={})))
    assert on.phys[PH_INT] == pytest.approx(math.sin(math.radians(35.0)), rel=1e-15)
    assert off.phys[PH_INT] == 0.0
