"""What an ensemble varies: ``--vary KEY=SPEC`` and the ``[ensemble]`` section, checked.

A variation names a numeric key of the case (``SECTION.KEY``, e.g. ``material.phi_bed``,
checked against :data:`unsgran.case.SCHEMA`) and gives either values or a range:

=================  =======================================================================
spec               meaning
=================  =======================================================================
``24:32:9``        9 evenly spaced values from 24 to 32 (both included) — ``grid`` only
``24,28,32``       these values — ``grid`` only
``24:32``          the range [24, 32] sampled by ``lhs`` (Latin hypercube)
``[24, 28, 32]``   (TOML only) these values — ``grid`` only
=================  =======================================================================

Values are in the key's own units (degrees for angles, metres for thicknesses...). Every
message of :class:`EnsembleError` names the file or option, the key and the fix.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from typing import Any

from unsgran.case import SCHEMA, Key, _resolve_section
from unsgran.errors import CaseError


class EnsembleError(CaseError):
    """An ensemble specification (``--vary``, ``[ensemble]``) is unusable."""


SAMPLES = ("grid", "lhs")
DEFAULT_THRESHOLDS = (0.1, 0.5, 1.0)  # [m] of peak thickness
DEFAULT_PERCENTILES = (5.0, 50.0, 95.0)  # [%]
MAX_MEMBERS = 100_000


def _sample(v) -> str | None:
    return None if v in SAMPLES else f"one of {list(SAMPLES)}"


_sample.choices = SAMPLES


def _count(v) -> str | None:
    return None if 1 <= v <= MAX_MEMBERS else f"a number of members in [1, {MAX_MEMBERS:,}]"


def _thresholds(v) -> str | None:
    ok = bool(v) and all(isinstance(t, int | float) and not isinstance(t, bool) and t > 0 for t in v)
    return None if ok else "a non-empty list of thicknesses [m] > 0"


def _percentiles(v) -> str | None:
    ok = bool(v) and all(isinstance(p, int | float) and not isinstance(p, bool) and 0 <= p <= 100 for p in v)
    return None if ok else "a non-empty list of percentiles in [0, 100]"


def _retries(v) -> str | None:
    return None if 0 <= v <= 10 else "a number of retries in [0, 10]"


#: The ``[ensemble]`` section (documented in docs/ensembles.md, generated from this).
ENSEMBLE_SCHEMA: dict[str, dict[str, Key]] = {
    "ensemble": {
        "vary": Key((dict,), None, 'case keys to vary: {"material.phi_bed" = "24:32:9", ...}'),
        "sample": Key((str,), "grid", "full-factorial grid or Latin-hypercube sample", _sample),
        "members": Key((int,), None, "number of members of an lhs sample", _count),
        "seed": Key((int,), 0, "seed of the lhs sample (the same seed gives the same members)"),
        "thresholds": Key(
            (list,), list(DEFAULT_THRESHOLDS), "peak thicknesses [m] of the exceedance maps", _thresholds
        ),
        "percentiles": Key(
            (list,), list(DEFAULT_PERCENTILES), "percentiles [%] of peak thickness and speed", _percentiles
        ),
        "retries": Key((int,), 1, "times a failed member is run again", _retries),
    }
}


@dataclass(frozen=True)
class Variation:
    """One varied case key: explicit ``values`` (grid) or ``bounds`` (lhs), in its units."""

    key: str  # "section.key"
    values: tuple[float, ...] | None = None
    bounds: tuple[float, float] | None = None
    integer: bool = False  # the key takes integers only (values are ints)
    where: str = ""  # the option or file entry it came from, for messages

    @property
    def section(self) -> str:
        return self.key.split(".")[0]

    @property
    def name(self) -> str:
        return self.key.split(".")[1]


@dataclass(frozen=True)
class EnsembleSpec:
    """A checked ensemble: what to vary, how to sample it and what to aggregate."""

    variations: tuple[Variation, ...]
    sample: str = "grid"
    members: int | None = None  # lhs only
    seed: int = 0
    thresholds: tuple[float, ...] = DEFAULT_THRESHOLDS  # [m]
    percentiles: tuple[float, ...] = DEFAULT_PERCENTILES  # [%]
    retries: int = 1

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(v.key for v in self.variations)


def numeric_keys(section: str) -> list[str]:
    """The keys of a case section that take numbers (those an ensemble can vary)."""
    return [k for k, spec in SCHEMA.get(section, {}).items() if float in spec.types or int in spec.types]


def check_key(key: str, where: str) -> Key:
    """The schema entry of a numeric case key ``SECTION.KEY``; :class:`EnsembleError` if none."""
    varying = [f"{s}.{k}" for s in SCHEMA for k in numeric_keys(s)]
    parts = key.split(".")
    if len(parts) != 2 or not all(parts):
        raise EnsembleError(
            f"{where}: {key!r} is not a case key; write SECTION.KEY, e.g. material.phi_bed "
            f"(numeric keys: {', '.join(varying)})"
        )
    section, name = parts
    if section not in SCHEMA or section == "boundaries":
        raise EnsembleError(
            f"{where}: {key!r}: no section [{section}] with numeric keys; known sections are "
            f"{[s for s in SCHEMA if numeric_keys(s)]}"
        )
    if name not in SCHEMA[section]:
        raise EnsembleError(
            f"{where}: {key!r}: [{section}] has no key {name!r}; its numeric keys are {numeric_keys(section)}"
        )
    if name not in numeric_keys(section):
        hint = " (every member shares one mesh)" if section == "mesh" else ""
        raise EnsembleError(
            f"{where}: {key!r} is not numeric{hint}; an ensemble varies numbers only — the numeric keys "
            f"are {', '.join(varying)}"
        )
    return SCHEMA[section][name]


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def _number(text: str, where: str, key: str) -> float:
    if not re.fullmatch(_NUMBER, text.strip()):
        raise EnsembleError(f"{where}: {key}: {text!r} is not a number")
    value = float(text)
    if not math.isfinite(value):
        raise EnsembleError(f"{where}: {key}: {text!r} is not a finite number")
    return value


def parse_variation(key: str, spec: Any, where: str) -> Variation:
    """A :class:`Variation` from ``LO:HI:N``, ``LO:HI``, ``A,B,C``, a number or a TOML list."""
    schema_key = check_key(key, where)
    integer = float not in schema_key.types
    usage = "LO:HI:N (N values), A,B,C (these values) or LO:HI (a range for --sample lhs)"
    if isinstance(spec, list | tuple):
        if not spec or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in spec):
            raise EnsembleError(f"{where}: {key} = {spec!r}; expected a non-empty list of numbers or {usage}")
        variation = Variation(key, values=tuple(float(v) for v in spec), where=where)
    elif isinstance(spec, int | float) and not isinstance(spec, bool):
        variation = Variation(key, values=(float(spec),), where=where)
    elif isinstance(spec, str) and ":" in spec:
        parts = spec.split(":")
        if len(parts) not in (2, 3):
            raise EnsembleError(f"{where}: {key}={spec!r}; expected {usage}")
        low, high = (_number(p, where, key) for p in parts[:2])
        if not low < high:
            raise EnsembleError(f"{where}: {key}={spec!r}; the range LO:HI needs LO < HI")
        if len(parts) == 2:
            variation = Variation(key, bounds=(low, high), where=where)
        else:
            if not re.fullmatch(r"\d+", parts[2].strip()) or not 2 <= int(parts[2]) <= MAX_MEMBERS:
                raise EnsembleError(
                    f"{where}: {key}={spec!r}; N (the number of values from LO to HI) must be an integer >= 2"
                )
            n = int(parts[2])
            values = tuple(low + (high - low) * i / (n - 1) for i in range(n))
            variation = Variation(key, values=values, where=where)
    elif isinstance(spec, str) and spec.strip():
        values = tuple(_number(p, where, key) for p in spec.split(","))
        variation = Variation(key, values=values, where=where)
    else:
        raise EnsembleError(f"{where}: {key}={spec!r}; expected {usage}")
    if integer:
        if variation.bounds is not None:
            raise EnsembleError(
                f"{where}: {key} takes integers; give its values (e.g. {key}=1,2) with --sample grid"
            )
        if not all(v == int(v) for v in variation.values):
            raise EnsembleError(f"{where}: {key} takes integers, got {list(variation.values)}")
        variation = replace(variation, values=tuple(int(v) for v in variation.values), integer=True)
    if variation.values is not None and len(set(variation.values)) != len(variation.values):
        raise EnsembleError(f"{where}: {key}: the values {list(variation.values)} repeat; give each once")
    return variation


def parse_cli_vary(text: str) -> tuple[str, str]:
    """Split one ``--vary KEY=SPEC`` option into key and spec."""
    key, sep, spec = text.partition("=")
    if not sep or not key.strip() or not spec.strip():
        raise EnsembleError(
            f"--vary {text!r}: expected KEY=SPEC, e.g. --vary material.phi_bed=24:32:9 "
            "(9 values) or --vary material.phi_bed=24:32 with --sample lhs"
        )
    return key.strip(), spec.strip()


def _flatten(table: dict) -> dict[str, Any]:
    """``{"material.phi_bed": s}`` and ``{"material": {"phi_bed": s}}`` both to dotted keys."""
    flat: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, dict):
            for sub, inner in value.items():
                flat[f"{key}.{sub}"] = inner
        else:
            flat[key] = value
    return flat


def ensemble_spec(
    section: dict | None,
    source: str,
    vary: list[str] = (),
    sample: str | None = None,
    members: int | None = None,
    seed: int | None = None,
    thresholds: list[float] | None = None,
    percentiles: list[float] | None = None,
    retries: int | None = None,
) -> EnsembleSpec:
    """The checked :class:`EnsembleSpec` of an ``[ensemble]`` section and command-line options.

    Options given here (``vary`` as ``KEY=SPEC`` strings) override the section's entries; a
    ``--vary`` of a key the section also varies replaces it.
    """
    given = dict(section or {})
    overrides = dict(
        sample=sample,
        members=members,
        seed=seed,
        thresholds=thresholds,
        percentiles=percentiles,
        retries=retries,
    )
    given.update({k: v for k, v in overrides.items() if v is not None})
    resolved = _resolve_section(source, "ensemble", given, ENSEMBLE_SCHEMA["ensemble"])
    variations: dict[str, Variation] = {}
    for key, spec in _flatten(resolved.get("vary", {})).items():
        variations[key] = parse_variation(key, spec, f"{source}: [ensemble] vary")
    for text in vary:
        key, spec = parse_cli_vary(text)
        variations[key] = parse_variation(key, spec, "--vary")
    if not variations:
        raise EnsembleError(
            f"{source}: nothing to vary; give --vary KEY=SPEC (e.g. --vary material.phi_bed=24:32:9) or "
            '[ensemble] vary = { "material.phi_bed" = "24:32:9" }'
        )
    kind = resolved["sample"]
    if kind == "lhs":
        if "members" not in resolved:
            raise EnsembleError(f"{source}: --sample lhs needs the number of members (--members N)")
        for v in variations.values():
            if v.bounds is None:
                raise EnsembleError(
                    f"{v.where}: {v.key}: --sample lhs samples ranges; give LO:HI "
                    f"(e.g. {v.key}={min(v.values or (0,)):g}:{max(v.values or (1,)):g})"
                )
    else:
        if "members" in resolved:
            raise EnsembleError(
                f"{source}: --members applies to --sample lhs; a grid has one member per combination"
            )
        for v in variations.values():
            if v.values is None:
                lo, hi = v.bounds
                raise EnsembleError(
                    f"{v.where}: {v.key}: a grid needs values; give LO:HI:N (e.g. {v.key}={lo:g}:{hi:g}:5) "
                    "or use --sample lhs --members N for a range"
                )
        count = math.prod(len(v.values) for v in variations.values())
        if count > MAX_MEMBERS:
            raise EnsembleError(f"{source}: the grid has {count:,} members; at most {MAX_MEMBERS:,}")
    return EnsembleSpec(
        variations=tuple(variations.values()),
        sample=kind,
        members=resolved.get("members"),
        seed=resolved["seed"],
        thresholds=tuple(float(t) for t in resolved["thresholds"]),
        percentiles=tuple(float(p) for p in resolved["percentiles"]),
        retries=resolved["retries"],
    )


__all__ = [
    "DEFAULT_PERCENTILES",
    "DEFAULT_THRESHOLDS",
    "ENSEMBLE_SCHEMA",
    "EnsembleError",
    "EnsembleSpec",
    "Variation",
    "check_key",
    "ensemble_spec",
    "parse_variation",
]
