"""Case files: TOML in, a validated and fully resolved :class:`Case` out.

Every key is declared once in :data:`SCHEMA` with its type, default and meaning; a key
that chooses among the names of a plug-in registry (rheologies, Riemann solvers, ...)
takes them from the registry, and a key whose default a solver dataclass declares
(:class:`~unsgran.numerics.options.Numerics`, the materials, ...) takes it from the
dataclass. Unknown keys, wrong types and out-of-range values raise :class:`CaseError`
naming the file, the key, what was expected and how to fix it. ``Case.to_toml()`` gives
the resolved case (defaults filled in), which every result file carries.
"""

from __future__ import annotations

import datetime
import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from unsgran.boundary_kinds import BOUNDARY_KINDS, DEFAULT_KIND
from unsgran.errors import CaseError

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


def default_of(section: str, key: str) -> Any:
    """The default of ``[section] key`` (None if it has none)."""
    default = _default(SCHEMA[section][key])
    return None if default is REQUIRED else default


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
SCHEMA: dict[str, dict[str, Key]] = {
    "mesh": {
        "file": Key((str,), doc="mesh file (gmsh .msh or any triangle mesh meshio reads)"),
        "build": Key(
            (dict,), None, "if the file is missing, build it: {kind = flume|plane|rectangle|dem, ...}"
        ),
        "reorder": Key(
            (bool,),
            True,
            "renumber cells and nodes along a Hilbert curve for memory locality (about 2x faster); "
            "every output keeps the file's numbering, results agree to round-off",
        ),
    },
    "terrain": {
        "dem": Key((str,), None, "DEM raster (GeoTIFF or ESRI ASCII) sampled at the nodes for z"),
        "crs": Key(
            (str,),
            None,
            "CRS of a DEM (or mesh) whose file has none, e.g. 'EPSG:32632', or 'local' (metres, no CRS)",
        ),
        "reproject": Key(
            (bool, str), False, "warp a geographic DEM: true = to its UTM zone, or a CRS like 'EPSG:32616'"
        ),
    },
    "release": {
        "raster": Key((str,), None, "raster of initial thickness [m] sampled at cell centroids"),
        "expression": Key(
            (str,), None, "initial thickness [m] as a formula of x, y, z (and s on chute meshes)"
        ),
        "polygon": Key(
            (str,), None, "release polygon(s) (GeoJSON, shapefile, GeoPackage), filled to polygon_thickness"
        ),
        "polygon_thickness": Key(
            (int, float, str),
            None,
            "thickness [m] in the release polygons, or the name of their attribute that holds it",
            _non_negative_thickness,
        ),
        "thickness": Key(
            (str,), "normal", "how the given thickness is measured", _one_of("normal", "vertical")
        ),
    },
    "material": {
        "model": Key((str,), "savage-hutter", "material model", _registered("models")),
        "preset": Key((str,), None, "fill in the paper's Table 1", _registered("presets")),
        "phi_bed": Key(NUM, None, "basal friction angle [deg] (required without a preset)", _angle),
        "phi_int": Key(NUM, None, "internal friction angle [deg] (default: phi_bed)", _angle),
        "earth_pressure": Key(
            (str,),
            Declared("SavageHutter", "earth_pressure"),
            "earth-pressure coefficient",
            _registered("earth_pressures"),
        ),
        "earth_pressure_rate": Key(
            NUM,
            Declared("SavageHutter", "earth_pressure_rate"),
            "velocity divergence [1/s] at which the savage-hutter k reaches its active or "
            "passive limit, blending from k = 1 at no deformation (0: sharp switch)",
            _non_negative,
        ),
        "density": Key(
            NUM,
            Declared("SavageHutter", "density"),
            "bulk density [kg/m^3]",
            _positive,
            later="or the preset's",
        ),
        # Iverson-Denlinger only:
        "fluid_fraction": Key(NUM, None, "pore-fluid volume fraction v_f [-]", _fraction),
        "fluid_viscosity": Key(NUM, None, "pore-fluid viscosity mu [Pa s]", _non_negative),
        "solid_density": Key(NUM, None, "grain density [kg/m^3]", _positive),
        "fluid_density": Key(NUM, None, "pore-fluid density [kg/m^3]", _positive),
        "diffusivity": Key(NUM, None, "hydraulic diffusivity D [m^2/s]", _non_negative),
        "pore_pressure_ratio": Key(
            (int, float, str), None, "initial lambda = p_b / (rho g_n h), a number or a raster file"
        ),
        "pore_pressure_transport": Key(
            (str,),
            Declared("IversonDenlinger", "pore_pressure_transport"),
            "conserved pore variable: h p_b or h lambda",
            _registered("pore_transports"),
            later="for iverson-denlinger",
        ),
        "max_pore_pressure_ratio": Key(
            NUM,
            Declared("IversonDenlinger", "max_pore_pressure_ratio"),
            "upper clip of lambda, < 1",
            _fraction,
            later="for iverson-denlinger",
        ),
        # Basal rheology (docs/rheology.md):
        "rheology": Key(
            (str,),
            None,
            "basal rheology (default coulomb, with phi_bed)",
            _registered("rheologies"),
        ),
        "voellmy_mu": Key(NUM, None, "Voellmy Coulomb coefficient mu [-]", _non_negative),
        "voellmy_xi": Key(NUM, None, "Voellmy turbulence coefficient xi [m/s^2]", _positive),
        "mu_s": Key(NUM, None, "mu(I): friction coefficient at rest mu_s [-]", _non_negative),
        "mu_2": Key(NUM, None, "mu(I): limiting friction coefficient mu_2 [-], > mu_s", _non_negative),
        "i_0": Key(NUM, None, "mu(I): inertial number I_0 [-]", _positive),
        "grain_diameter": Key(NUM, None, "mu(I): grain diameter d [m]", _positive),
    },
    "entrainment": {  # docs/entrainment.md; no law: the bed does not erode
        "erodible_depth": Key(
            (int, float, str),
            None,
            "erodible bed depth [m], a number or a raster file sampled at cell centroids",
            _non_negative_depth,
        ),
        "law": Key((str,), None, "entrainment law", _registered("entrainment_laws")),
        "rate": Key(NUM, None, "constant: erosion rate [m/s]", _positive),
        "erosion_energy": Key(NUM, None, "shear-threshold: specific erosion energy e_b [J/kg]", _positive),
        "critical_stress": Key(
            NUM,
            None,
            "shear-threshold: basal shear stress tau_c [Pa] below which nothing erodes (0)",
            _non_negative,
        ),
    },
    "physics": {
        "gravity": Key(NUM, Declared("Model", "gravity"), "gravitational acceleration [m/s^2]", _positive),
        "basal_friction": Key((bool,), Declared("Switches", "basal_friction"), "Coulomb basal friction"),
        "basal_drag": Key(
            (bool,), Declared("Switches", "basal_drag"), "pore-fluid basal drag -3 v_f mu u / (rho h)"
        ),
        "viscous_diffusion": Key(
            (bool,), Declared("Switches", "viscous_diffusion"), "viscous diffusion v_f mu h lap(u) / rho"
        ),
        "internal_friction": Key(
            (bool,),
            Declared("Switches", "internal_friction"),
            "cross-slope internal friction of eqs. (3)-(4) (with lambda = 0 for a dry material); "
            "default: on for iverson-denlinger, off for savage-hutter (Savage & Hutter's theory "
            "neglects the cross-slope stress gradients)",
        ),
        "pore_pressure_diffusion": Key(
            (bool,), Declared("Switches", "pore_pressure_diffusion"), "basal pore-pressure drainage (eq. 5)"
        ),
        "curvature": Key(
            (bool,), Declared("Switches", "curvature"), "bed curvature in the basal normal stress"
        ),
    },
    "numerics": {
        "scheme": Key((str,), Declared("Numerics", "scheme"), "", _registered("schemes")),
        "order": Key((int,), Declared("Numerics", "order"), "order of accuracy", _one_of(1, 2)),
        "riemann": Key(
            (str,), Declared("Numerics", "riemann"), "Riemann solver", _registered("riemann_solvers")
        ),
        "cfl": Key(NUM, Declared("Numerics", "cfl"), "Courant number on the cell inradius", _cfl),
        "h_dry": Key(
            NUM,
            Declared("Numerics", "h_dry"),
            "thickness [m] below which cells carry no momentum, in (0, 1]",
            _small_thickness,
        ),
        "rest_speed": Key(
            NUM, Declared("Numerics", "rest_speed"), "speed [m/s] counted as at rest", _non_negative
        ),
        "rest_fraction": Key(
            NUM,
            Declared("Numerics", "rest_fraction"),
            "at rest when the volume moving faster than rest_speed is at most this fraction of "
            "the volume in the domain (0: nothing may move; 0.001 is a physical choice for "
            "terrain, where films on slopes steeper than the friction angle slide on)",
            _fraction,
        ),
        "rest_thickness": Key(
            NUM,
            Declared("Numerics", "rest_thickness"),
            "thickness [m] below which a cell is left out of the at-rest test (a thin residue "
            "that goes on sliding on slopes steeper than the friction angle)",
            _non_negative,
        ),
    },
    "time": {
        "end": Key(NUM, REQUIRED, "end time [s]", _positive),
        "output_interval": Key(NUM, REQUIRED, "time between outputs [s]", _positive),
        "stop_at_rest": Key((bool,), False, "stop at the first output where all is at rest"),
        "output_times": Key(
            (list,),
            None,
            "output times [s] instead of every output_interval (0 and end are always outputs)",
            _times,
        ),
        "reference": Key(
            (str,),
            "1970-01-01T00:00:00Z",
            "date-time of t = 0 (ISO 8601, UTC if no zone is given): result.nc's time axis is "
            "seconds since it",
            _iso_time,
        ),
    },
    "boundaries": {},  # free keys: boundary group name -> a kind (unsgran.boundary_kinds)
    "output": {
        "rasters": Key(
            (bool,), False, "hazard GeoTIFFs (peak thickness, speed, pressure, deposit, arrival), runout.gpkg"
        ),
        "vtu": Key((bool,), False, "ParaView time series: paraview/result.pvd + one .vtu per output time"),
        "render": Key((bool,), False, "3-D images, an animation and maps of the peak fields (render/)"),
        "threshold": Key(
            NUM, None, "thickness [m] counted as reached (default 1 % of the largest initial h)", _positive
        ),
        "raster_cell_size": Key(
            NUM,
            None,
            "raster cell [m] (default: the mesh's resolution, half its median plan edge rounded "
            "down to 1, 1.2, 1.5, 2, 2.5, 3, 4, 5, 6 or 8 x 10^k)",
            _positive,
        ),
        "raster_grid": Key(
            (str,),
            "mesh",
            "grid of the hazard rasters: at the mesh's resolution (aligned to the DEM's cells "
            "when there is a DEM) or the DEM's own cells",
            _one_of(*RASTER_GRIDS),
        ),
        "render_times": Key(
            (list,), None, "times [s] of the 3-D images, in [0, end] (default: 4 spread over the run)", _times
        ),
        "animation": Key((str,), "mp4", "animation of the rendered flow", _one_of(*ANIMATIONS)),
        "exaggeration": Key(NUM, 1.0, "vertical exaggeration of the 3-D pictures", _positive),
        "checkpoint_interval": Key(
            NUM,
            60.0,
            "least wall-clock seconds between checkpoints (result.nc, checkpoint.npz); the "
            "spacing grows to a quarter of the wall time so far",
            _non_negative,
        ),
        "variables": Key(
            (list,),
            None,
            "fields on (time, face) written to result.nc (default: all the run has); h is required",
            _variables,
        ),
        "precision": Key(
            (str,),
            "single",
            "storage of the fields on (time, face): float32 or float64 (volumes, peaks, "
            "coordinates and time are float64 either way)",
            _one_of("single", "double"),
        ),
    },
}


@dataclass(frozen=True)
class Case:
    """A resolved case: ``sections`` holds every section with defaults filled in."""

    source: str
    base_dir: Path
    sections: dict[str, dict[str, Any]]

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.sections[section]

    @property
    def name(self) -> str:
        return Path(self.source).stem if self.source != "<dict>" else "case"

    def path(self, value: str) -> Path:
        """A path from the case file, relative to the case file's folder."""
        p = Path(value).expanduser()
        return p if p.is_absolute() else self.base_dir / p

    def to_toml(self) -> str:
        return dumps_toml(self.sections)

    @classmethod
    def load(cls, path: str | Path) -> Case:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise CaseError(f"case file {path} does not exist") from None
        except UnicodeDecodeError as err:
            raise CaseError(
                f"{path}: not UTF-8 text (byte {err.start}: {err.object[err.start : err.start + 1]!r}); "
                "save the case file as UTF-8"
            ) from None
        except IsADirectoryError:
            raise CaseError(f"case file {path} is a folder, not a file") from None
        except OSError as err:
            raise CaseError(f"cannot read case file {path}: {err}") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise CaseError(f"{path}: not valid TOML: {err}") from None
        return cls.from_dict(data, base_dir=path.resolve().parent, source=str(path))

    @classmethod
    def from_dict(cls, data: dict, base_dir: str | Path = ".", source: str = "<dict>") -> Case:
        if not isinstance(data, dict):
            raise CaseError(f"{source}: a case is a table of sections")
        unknown = sorted(set(data) - set(SCHEMA))
        if "ensemble" in unknown:
            raise CaseError(
                f"{source}: the [ensemble] section describes an ensemble of runs; run it with "
                f"`unsgran ensemble {source}` (or remove the section to run the case once)"
            )
        if unknown:
            raise CaseError(f"{source}: unknown section(s) {unknown}; known sections are {list(SCHEMA)}")
        sections = {name: _resolve_section(source, name, data.get(name, {})) for name in SCHEMA}
        _check_consistency(source, sections)
        return cls(source=source, base_dir=Path(base_dir), sections=sections)


def _resolve_section(
    source: str, name: str, given: Any, keys: dict[str, Key] | None = None
) -> dict[str, Any]:
    """Check a section's keys against ``keys`` (default ``SCHEMA[name]``) and fill defaults."""
    if not isinstance(given, dict):
        raise CaseError(f"{source}: [{name}] must be a table, got {type(given).__name__}")
    if name == "boundaries":
        return {group: _boundary(source, group, value) for group, value in given.items()}
    keys = SCHEMA[name] if keys is None else keys
    unknown = sorted(set(given) - set(keys))
    if unknown:
        raise CaseError(f"{source}: unknown key(s) {unknown} in [{name}]; known keys are {sorted(keys)}")
    out = {}
    for key, spec in keys.items():
        if key not in given:
            default = None if spec.later else _default(spec)
            if default is REQUIRED:
                raise CaseError(f"{source}: [{name}] {key} is required ({spec.doc})")
            if default is not None:
                out[key] = default
            continue
        value = given[key]
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 2**63:
            raise CaseError(f"{source}: [{name}] {key} = {value}; expected a number of at most 2^63")
        ok = isinstance(value, spec.types) and not (isinstance(value, bool) and bool not in spec.types)
        if not ok:
            want = " or ".join(t.__name__ for t in spec.types)
            raise CaseError(
                f"{source}: [{name}] {key} = {value!r} has type {type(value).__name__}; expected {want}"
                + (f" ({spec.doc})" if spec.doc else "")
            )
        if spec.check is not None and (problem := spec.check(value)) is not None:
            raise CaseError(f"{source}: [{name}] {key} = {value!r}; expected {problem}")
        out[key] = float(value) if spec.types == NUM else value
    return out


def _boundary(source: str, group: str, value: Any) -> str | dict[str, Any]:
    """A ``[boundaries]`` entry: a kind's name, or an inline table ``{ kind = ..., KEY = ... }``
    with exactly the kind's keys (:data:`unsgran.boundary_kinds.BOUNDARY_KINDS`)."""
    where = f"{source}: [boundaries] {group}"
    choices = " or ".join(repr(k) for k in BOUNDARY_KINDS)
    kind = value.get("kind") if isinstance(value, dict) else value
    if not isinstance(kind, str) or kind not in BOUNDARY_KINDS:
        shown = f"kind = {kind!r}" if isinstance(value, dict) else f"= {value!r}"
        raise CaseError(f"{where} {shown}; expected the kind {choices}")
    keys = BOUNDARY_KINDS[kind].keys
    example = ", ".join(f'{k} = "..."' for k in keys)
    if not isinstance(value, dict):
        if keys:
            raise CaseError(
                f'{where} = {kind!r} needs {sorted(keys)}: write {group} = {{ kind = "{kind}", {example} }}'
            )
        return kind
    if unknown := sorted(set(value) - {"kind", *keys}):
        raise CaseError(f"{where}: unknown key(s) {unknown}; a {kind!r} boundary takes {['kind', *keys]}")
    if missing := sorted(set(keys) - set(value)):
        raise CaseError(
            f"{where}: a {kind!r} boundary needs {missing} ({'; '.join(keys[k] for k in missing)})"
        )
    for key in keys:
        if not isinstance(value[key], str) or not value[key].strip():
            raise CaseError(f"{where}: {key} = {value[key]!r}; expected a file name ({keys[key]})")
    return {"kind": kind, **{key: value[key] for key in keys}}


def _check_consistency(source: str, s: dict[str, dict[str, Any]]) -> None:
    rel = s["release"]
    if sum(key in rel for key in ("raster", "expression", "polygon")) != 1:
        raise CaseError(f"{source}: [release] needs exactly one of 'raster', 'expression' or 'polygon'")
    if ("polygon" in rel) != ("polygon_thickness" in rel):
        raise CaseError(
            f"{source}: [release] 'polygon' and 'polygon_thickness' go together (the polygons and their "
            "thickness [m], or the attribute holding it)"
        )
    _resolve_material(source, s["material"])
    mat = s["material"]
    if mat["earth_pressure"] == "savage-hutter" and mat["phi_int"] < mat["phi_bed"]:
        raise CaseError(
            f"{source}: [material] phi_int = {mat['phi_int']} < phi_bed = {mat['phi_bed']}; the "
            "Savage-Hutter earth pressure needs phi_int >= phi_bed (or earth_pressure = 'hydrostatic')"
        )
    t = s["time"]
    if t["output_interval"] > t["end"]:
        raise CaseError(f"{source}: [time] output_interval = {t['output_interval']} exceeds end = {t['end']}")
    if t["end"] / t["output_interval"] > MAX_OUTPUTS:
        raise CaseError(
            f"{source}: [time] end / output_interval = {t['end'] / t['output_interval']:.3g} outputs; "
            f"at most {MAX_OUTPUTS:,} are kept in memory and written — increase output_interval"
        )
    if late := [x for x in t.get("output_times", []) if x > t["end"]]:
        raise CaseError(f"{source}: [time] output_times {late} are after end = {t['end']}")
    late = [r for r in s["output"].get("render_times", []) if r > t["end"]]
    if late:
        raise CaseError(
            f"{source}: [output] render_times {late} lie after [time] end = {t['end']}; expected times in "
            f"[0, {t['end']}] s"
        )
    _check_entrainment(source, s["entrainment"])
    _check_build(source, s["mesh"].get("build"))


def _check_entrainment(source: str, ent: dict[str, Any]) -> None:
    """A law and an erodible depth go together; the law's keys are checked."""
    from unsgran.physics.entrainment import law_from_keys

    if ("law" in ent) != ("erodible_depth" in ent):
        raise CaseError(
            f"{source}: [entrainment] 'law' and 'erodible_depth' go together (how the bed erodes and "
            "how deep it is erodible [m])"
        )
    if "law" in ent:
        law_from_keys(ent["law"], ent, source)
    elif extra := sorted(k for k in ent if k != "erodible_depth"):
        raise CaseError(f"{source}: [entrainment] {extra} need a law")


#: Largest number of output times a case may ask for (every output is kept in memory).
MAX_OUTPUTS = 1_000_000


def _check_build(source: str, build: dict | None) -> None:
    """``[mesh] build`` is an inline table of builder arguments: scalars, or lists of strings
    (``obstacles = ["a.gpkg", "b.gpkg"]``)."""
    for key, value in (build or {}).items():
        strings = isinstance(value, list) and all(isinstance(v, str) for v in value)
        if not isinstance(value, str | int | float | bool) and not strings:
            raise CaseError(
                f"{source}: [mesh] build.{key} = {value!r}; expected a number, string, boolean or list of "
                "strings (the arguments of the mesh builder)"
            )


#: [material] keys of the iverson-denlinger model only
ID_KEYS = (
    "fluid_fraction",
    "fluid_viscosity",
    "solid_density",
    "fluid_density",
    "diffusivity",
    "pore_pressure_ratio",
    "pore_pressure_transport",
    "max_pore_pressure_ratio",
)
#: [material] key -> field of the material dataclasses (and of the presets, which set
#: the first nine)
MATERIAL_FIELDS = {
    "phi_bed": "phi_bed_deg",
    "phi_int": "phi_int_deg",
    "density": "density",
    "fluid_fraction": "fluid_fraction",
    "fluid_viscosity": "fluid_viscosity",
    "solid_density": "solid_density",
    "fluid_density": "fluid_density",
    "diffusivity": "diffusivity",
    "pore_pressure_ratio": "pore_pressure_ratio",
    "earth_pressure": "earth_pressure",
    "earth_pressure_rate": "earth_pressure_rate",
    "pore_pressure_transport": "pore_pressure_transport",
    "max_pore_pressure_ratio": "max_pore_pressure_ratio",
}
DRY_PRESET_KEYS = ("phi_bed", "phi_int", "density")


def _resolve_material(source: str, mat: dict[str, Any]) -> None:
    """Fill a preset's values (explicit keys win), defaults, and check model-specific keys."""
    from unsgran.physics.model import PRESETS

    saturated = mat["model"] == "iverson-denlinger"
    if "preset" in mat:
        preset = PRESETS[mat["preset"]]
        for key, name in MATERIAL_FIELDS.items():
            if name in preset and key not in mat and (saturated or key in DRY_PRESET_KEYS):
                mat[key] = preset[name]
    _resolve_rheology(source, mat)
    if "phi_bed" not in mat:
        raise CaseError(
            f"{source}: [material] phi_bed is required (basal friction angle [deg]) unless a preset is given"
        )
    mat.setdefault("phi_int", mat["phi_bed"])
    mat.setdefault("density", default_of("material", "density"))
    if saturated:
        for key in ID_KEYS:
            if SCHEMA["material"][key].later:
                mat.setdefault(key, default_of("material", key))
        missing = [k for k in ID_KEYS if k not in mat]
        if missing:
            raise CaseError(
                f"{source}: [material] model = 'iverson-denlinger' needs {missing} "
                "(or preset = 'paper-saturated' / 'paper-dry' to take the paper's Table 1)"
            )
    elif extra := [k for k in ID_KEYS if k in mat]:
        raise CaseError(
            f"{source}: [material] {extra} apply to model = 'iverson-denlinger' only; "
            "remove them or set the model"
        )


def _resolve_rheology(source: str, mat: dict[str, Any]) -> None:
    """Check the rheology's keys; phi_bed defaults to the angle of its static friction."""
    from unsgran.physics.rheology import DEFAULT_RHEOLOGY, RHEOLOGIES, rheology_from_keys, rheology_keys

    name = mat.get("rheology", DEFAULT_RHEOLOGY)
    own = RHEOLOGIES[name][1]
    if foreign := sorted(k for k in rheology_keys() if k in mat and k not in own):
        raise CaseError(
            f"{source}: [material] {foreign} do not apply to rheology = {name!r}; remove them or set "
            "the rheology"
        )
    if name != "coulomb":
        try:
            law = rheology_from_keys(name, mat, 0.0)
        except CaseError as err:
            raise CaseError(f"{source}: {err}") from None
        mat.setdefault("phi_bed", math.degrees(math.atan(law.static_friction())))


def dumps_toml(sections: dict[str, dict[str, Any]]) -> str:
    """TOML text of a two-level table of scalars (and one level of inline tables)."""
    lines = []
    for name, table in sections.items():
        lines.append(f"[{name}]")
        for key, value in table.items():
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


def _toml_key(key: str) -> str:
    # TOML bare keys are ASCII letters, digits, "_" and "-" only; anything else is quoted.
    return key if _BARE_KEY.fullmatch(key) else _toml_value(key)


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _toml_string(v: str) -> str:
    """A TOML basic string: backslash, quote and control characters escaped."""
    out = []
    for ch in v:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ch == "\x7f":
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _boundaries_markdown() -> list[str]:
    """The ``[boundaries]`` reference: one row per boundary kind of the registry."""
    lines = [
        f"Free keys: boundary group name = a kind, or an inline table `{{ kind = ..., KEY = ... }}` for a "
        f'kind with keys (groups not named are `"{DEFAULT_KIND}"`).',
        "",
        "| kind | keys | meaning |",
        "|---|---|---|",
    ]
    for kind in BOUNDARY_KINDS.values():
        keys = "; ".join(f"`{k}`: {doc}" for k, doc in kind.keys.items()) or "—"
        lines.append(f"| `{kind.name}` | {keys} | {kind.doc} |")
    return [*lines, ""]


def schema_markdown(schema: dict[str, dict[str, Key]] | None = None) -> str:
    """A Markdown reference of every case-file key (docs/case-file.md is generated from it).

    ``schema`` defaults to :data:`SCHEMA`; other sections (``[ensemble]``) pass their own.
    """
    lines = []
    for name, keys in (SCHEMA if schema is None else schema).items():
        lines += [f"### [{name}]", ""]
        if not keys:
            lines += _boundaries_markdown()
            continue
        lines += ["| key | type | default | meaning |", "|---|---|---|---|"]
        for key, spec in keys.items():
            types = " or ".join(t.__name__ for t in spec.types)
            value = _default(spec)
            if spec.later:
                default = f"{value!r} ({spec.later})"
            elif value is REQUIRED:
                default = "required"
            else:
                default = "—" if value is None else repr(value)
            doc = spec.doc
            if choices := choices_of(spec):
                doc += (": " if doc else "") + " / ".join(f"`{c}`" for c in choices)
            lines.append(f"| `{key}` | {types} | {default} | {doc} |")
        lines.append("")
    return "\n".join(lines)
