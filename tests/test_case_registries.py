"""The case schema and the registries and dataclasses it reads: every name a registry
holds is a value its key accepts (and nothing else is), every key an entry takes is a
schema key, and the defaults a case resolves to are the solver dataclasses' own."""

from __future__ import annotations

from dataclasses import asdict, fields

import pytest

from unsgran.boundary_kinds import BOUNDARY_KINDS
from unsgran.case import ANIMATIONS, MATERIAL_FIELDS, RASTER_GRIDS, SCHEMA, Case, choices_of
from unsgran.io import ugrid
from unsgran.numerics import riemann
from unsgran.numerics.options import SCHEMES, Numerics
from unsgran.physics import entrainment, model, pore, rheology

BASE = {
    "mesh": {"file": "m.msh"},
    "release": {"expression": "0.01"},
    "material": {"phi_bed": 30.0},
    "time": {"end": 1.0, "output_interval": 0.5},
}

#: (section, key) -> the registry whose names it chooses from, read from its owner here
#: (not through unsgran.case), so that a key reading a copy or the wrong table fails.
REGISTRIES = {
    ("numerics", "scheme"): SCHEMES,
    ("numerics", "riemann"): riemann.SOLVERS,
    ("material", "model"): model.MODELS,
    ("material", "preset"): model.PRESETS,
    ("material", "earth_pressure"): model.EARTH_PRESSURES,
    ("material", "pore_pressure_transport"): pore.TRANSPORTS,
    ("material", "rheology"): rheology.RHEOLOGIES,
    ("entrainment", "law"): entrainment.LAWS,
    ("output", "precision"): ugrid.PRECISIONS,
    ("output", "raster_grid"): RASTER_GRIDS,
    ("output", "animation"): ANIMATIONS,
}


@pytest.mark.parametrize(("section", "key"), list(REGISTRIES))
def test_a_key_accepts_exactly_the_names_of_its_registry(section, key):
    spec = SCHEMA[section][key]
    names = tuple(REGISTRIES[section, key])
    assert choices_of(spec) == names, f"[{section}] {key} does not choose from its registry"
    for name in names:
        assert spec.check(name) is None, f"[{section}] {key} refuses {name!r}, an entry of its registry"
    assert spec.check("not-registered") is not None


def test_every_key_of_a_rheology_or_an_entrainment_law_is_a_schema_key():
    for name, (_, keys) in rheology.RHEOLOGIES.items():
        assert set(keys) <= set(SCHEMA["material"]), f"rheology {name!r}: keys missing from [material]"
    for name, (_, keys, _) in entrainment.LAWS.items():
        assert set(keys) <= set(SCHEMA["entrainment"]), f"law {name!r}: keys missing from [entrainment]"


def test_every_material_key_is_a_field_of_the_material_dataclasses():
    own = {f.name for f in fields(model.IversonDenlinger)}
    assert set(MATERIAL_FIELDS) <= set(SCHEMA["material"])
    assert set(MATERIAL_FIELDS.values()) <= own
    for name, preset in model.PRESETS.items():
        assert set(preset) <= set(MATERIAL_FIELDS.values()), f"preset {name!r} sets a field no key has"


@pytest.mark.parametrize("kind", list(BOUNDARY_KINDS))
def test_every_boundary_kind_is_accepted(kind):
    keys = BOUNDARY_KINDS[kind].keys
    value = {"kind": kind, **{k: "file.csv" for k in keys}} if keys else kind
    case = Case.from_dict({**BASE, "boundaries": {"side": value}})
    assert case["boundaries"]["side"] == value


def test_defaults_are_the_solver_dataclasses_defaults():
    case = Case.from_dict(BASE)
    assert case["numerics"] == asdict(Numerics()), "[numerics] keys and defaults are Numerics' fields"
    switches = {f.name: f.default for f in fields(model.Switches) if f.default is not None}
    assert {k: v for k, v in case["physics"].items() if k != "gravity"} == switches
    gravity = next(f.default for f in fields(model.Model) if f.name == "gravity")
    assert case["physics"]["gravity"] == gravity
    dry = {f.name: f.default for f in fields(model.SavageHutter)}
    for key in ("earth_pressure", "earth_pressure_rate", "density"):
        assert case["material"][key] == dry[MATERIAL_FIELDS[key]]
    wet = Case.from_dict({**BASE, "material": {"model": "iverson-denlinger", "preset": "paper-saturated"}})
    saturated = {f.name: f.default for f in fields(model.IversonDenlinger)}
    for key in ("pore_pressure_transport", "max_pore_pressure_ratio"):
        assert wet["material"][key] == saturated[key]
