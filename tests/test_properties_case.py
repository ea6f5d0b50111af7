"""The case loader on random input (hypothesis): it accepts a case or raises CaseError — never
anything else — and an accepted case survives its own TOML (the text every result.nc and
checkpoint carries) unchanged.

Three sources of input: random tables shaped like cases (the known sections and keys with
values of every TOML type, including NaN, infinities, huge integers, odd strings and
nested tables), a valid case with a few of its values replaced, and random text — either
arbitrary or a valid case file with characters inserted and deleted.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from unsgran.case import SCHEMA, Case, choices_of
from unsgran.errors import CaseError

PROPERTY = settings(
    deadline=None, derandomize=True, max_examples=200, suppress_health_check=[HealthCheck.too_slow]
)

BASE = {
    "mesh": {"file": "m.msh"},
    "release": {"expression": "0.01"},
    "material": {"phi_bed": 30.0},
    "time": {"end": 1.0, "output_interval": 0.5},
}
BASE_TEXT = """
[mesh]
file = "m.msh"
build = { kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.04 }

[release]
expression = "where(x < 0.5, 0.03, 0.0)"

[material]
phi_bed = 25.0
phi_int = 30.0
earth_pressure = "savage-hutter"

[numerics]
cfl = 0.9

[time]
end = 0.6
output_interval = 0.2

[output]
checkpoint_interval = 30

[boundaries]
east = "open"
"""

WORDS = sorted(
    {c for keys in SCHEMA.values() for key in keys.values() for c in choices_of(key)}
    | {"wall", "open", "m.msh", "0.01", "x", ""},
    key=repr,
)
KEYS = sorted({k for keys in SCHEMA.values() for k in keys} | {"kind", "east", "bogus"})
scalars = st.one_of(
    st.booleans(),
    st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(WORDS),
    st.datetimes(),  # TOML has dates; no key takes one
)
values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=6,
)
sections = st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=6), values, max_size=6)
tables = st.dictionaries(st.sampled_from([*SCHEMA, "bogus"]), sections | values, max_size=9)


@st.composite
def near_valid(draw) -> dict:
    """BASE with 1-4 values set to random ones (known keys, so the checks are reached)."""
    data = {k: dict(v) for k, v in BASE.items()}
    for _ in range(draw(st.integers(1, 4))):
        section = draw(st.sampled_from(list(SCHEMA)))
        key = draw(st.sampled_from(sorted(SCHEMA[section]))) if SCHEMA[section] else draw(st.text(max_size=6))
        data.setdefault(section, {})[key] = draw(values)
    return data


def load_or_case_error(data: dict) -> Case | None:
    try:
        return Case.from_dict(data, source="fuzz.toml")
    except CaseError as err:
        assert str(err).startswith("fuzz.toml: "), str(err)
        return None


@PROPERTY
@given(data=st.one_of(tables, near_valid()))
def test_random_tables_load_or_raise_case_error(data):
    case = load_or_case_error(data)
    if case is not None:
        again = Case.from_dict(tomllib.loads(case.to_toml()), source="fuzz.toml")
        assert again.sections == case.sections


@pytest.fixture(scope="module")
def case_path(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz") / "case.toml"


@st.composite
def mangled_text(draw) -> str:
    """The valid case file with a few characters inserted, deleted or replaced."""
    text = BASE_TEXT
    for _ in range(draw(st.integers(1, 6))):
        i = draw(st.integers(0, len(text)))
        what = draw(st.sampled_from(["insert", "delete", "replace"]))
        piece = draw(
            st.text(alphabet=st.sampled_from('[]{}="\n.,#-+e0123456789 abtnf\\'), min_size=1, max_size=3)
        )
        if what == "insert":
            text = text[:i] + piece + text[i:]
        elif what == "delete":
            text = text[:i] + text[i + len(piece) :]
        else:
            text = text[:i] + piece + text[i + len(piece) :]
    return text


@PROPERTY
@given(text=st.one_of(st.text(max_size=200), mangled_text()))
def test_random_text_loads_or_raises_case_error(case_path, text):
    case_path.write_text(text, encoding="utf-8")
    try:
        case = Case.load(case_path)
    except CaseError as err:
        assert str(case_path) in str(err), str(err)
        return
    again = Case.from_dict(tomllib.loads(case.to_toml()), source=str(case_path))
    assert again.sections == case.sections


def test_the_unmangled_base_text_is_valid(case_path):
    case_path.write_text(BASE_TEXT)
    case = Case.load(case_path)
    assert case["output"]["checkpoint_interval"] == 30.0 and case["boundaries"] == {"east": "open"}
