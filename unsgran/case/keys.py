"""Case-file keys: what a key accepts (:class:`Key`), where its default comes from, and
the checks of its values, each returning what was expected or None."""

from __future__ import annotations

import datetime
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

REQUIRED = object()  # marker: the key has no default


@dataclass(frozen=True)
class Declared:
    """The default of a key that a field of a solver dataclass declares: ``owner`` names
    the dataclass (a key of :func:`_dataclasses`), ``field`` its field."""

    owner: str
    field: str

    def value(self) -> Any:
        return next(f.default for f in fields(_dataclasses()[self.owner]) if f.name == self.field)


@dataclass(frozen=True)
class Key:
    """One case-file key: accepted types, default and a check returning an error or None.

    ``default`` is a value, None (no default: the key is left out unless given),
    :data:`REQUIRED`, or :class:`Declared` (read from its dataclass when a case is
    resolved)."""

    types: tuple[type, ...]
    default: Any = REQUIRED
    doc: str = ""
    check: Callable[[Any], str | None] | None = None
    #: non-empty for a [material] key whose default is applied after the presets (by
    #: :func:`_resolve_material`, not with the section): when, in the reference's words
    later: str = ""


def _default(key: Key) -> Any:
    """The default of ``key`` (its :class:`Declared` default read from its dataclass)."""
    return key.default.value() if isinstance(key.default, Declared) else key.default


def _positive(v) -> str | None:
    return None if v > 0 and math.isfinite(v) else "a finite number > 0"


def _non_negative(v) -> str | None:
    return None if v >= 0 and math.isfinite(v) else "a finite number >= 0"


def _small_thickness(v) -> str | None:
    return None if 0 < v <= 1.0 else "a thickness [m] in (0, 1]"


def _angle(v) -> str | None:
    return None if 0 <= v < 90 else "an angle in degrees in [0, 90)"


def _one_of(*choices: str) -> Callable[[Any], str | None]:
    def check(v):
        return None if v in choices else f"one of {list(choices)}"

    check.choices = choices  # for the generated reference
    return check


def _registered(registry: str) -> Callable[[Any], str | None]:
    """:func:`_one_of` the names of the plug-in registry ``registry`` (a key of
    :func:`_registry`), read from it when a case is checked."""

    def names() -> tuple[str, ...]:
        return tuple(_registry(registry))

    def check(v):
        return None if v in names() else f"one of {list(names())}"

    check.choices = names
    return check


def choices_of(key: Key) -> tuple:
    """The values a key accepts, if its check is a choice among names (else ())."""
    choices = getattr(key.check, "choices", ())
    return tuple(choices() if callable(choices) else choices)


# The registries and dataclasses below are imported when a case is checked or resolved,
# not with this module: their modules import Numba, and importing this one stays light.


def _registry(registry: str):
    """The plug-in registry whose names a key chooses from."""
    from unsgran.numerics.options import RIEMANN_SOLVERS, SCHEMES
    from unsgran.physics import entrainment, model, rheology

    return {
        "models": model.MODELS,
        "presets": model.PRESETS,
        "earth_pressures": model.EARTH_PRESSURES,
        "pore_transports": model.PORE_TRANSPORTS,
        "rheologies": rheology.RHEOLOGIES,
        "entrainment_laws": entrainment.LAWS,
        "schemes": SCHEMES,
        "riemann_solvers": RIEMANN_SOLVERS,
    }[registry]


def _dataclasses() -> dict[str, type]:
    """The solver dataclasses whose field defaults are the defaults of case keys
    (:class:`Declared`), by class name."""
    from unsgran.numerics.options import Numerics
    from unsgran.physics.model import IversonDenlinger, Model, SavageHutter, Switches

    return {c.__name__: c for c in (Numerics, SavageHutter, IversonDenlinger, Switches, Model)}


def _fraction(v) -> str | None:
    return None if 0 <= v < 1 else "a fraction in [0, 1)"


def _cfl(v) -> str | None:
    return None if 0 < v <= 1 else "a Courant number in (0, 1]"


def _non_negative_thickness(v) -> str | None:
    if isinstance(v, str):
        return None if v.strip() else "a thickness [m] or the name of a polygon attribute"
    return _non_negative(v)


def _non_negative_depth(v) -> str | None:
    if isinstance(v, str):
        return None if v.strip() else "a depth [m] or the name of a raster file"
    return _non_negative(v)


def _times(v) -> str | None:
    ok = all(isinstance(t, int | float) and not isinstance(t, bool) and t >= 0 for t in v)
    return None if ok and v else "a non-empty list of times [s] >= 0"


def _iso_time(v) -> str | None:
    try:  # what unsgran.io.ugrid.parse_reference reads (then taken to UTC)
        datetime.datetime.fromisoformat(v.strip())
    except ValueError:
        return "an ISO 8601 date-time, e.g. '2024-03-01T14:30:00Z' (UTC if no zone is given)"
    return None


#: Names ``[output] variables`` chooses from: the fields on (time, face) of result.nc.
OUTPUT_VARIABLES = ("h", "velocity", "speed", "pore_pressure_ratio", "pore_pressure", "erosion_depth")


#: Grids ``[output] raster_grid`` (and ``unsgran export --raster-grid``) chooses from.
RASTER_GRIDS = ("mesh", "dem")
#: Animations ``[output] animation`` (and ``unsgran render --animation``) chooses from.
ANIMATIONS = ("mp4", "gif", "none")


def _variables(v) -> str | None:
    ok = all(isinstance(name, str) and name in OUTPUT_VARIABLES for name in v) and "h" in v
    return None if ok else f'a list of names from {list(OUTPUT_VARIABLES)} that includes "h"'


NUM = (int, float)
