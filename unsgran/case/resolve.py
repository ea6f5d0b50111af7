"""A case file resolved: its sections checked against :data:`~unsgran.case.schema.SCHEMA`,
defaults and presets filled in, and the keys that depend on each other checked together
(:class:`Case`)."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from unsgran.boundary_kinds import BOUNDARY_KINDS
from unsgran.case.keys import NUM, REQUIRED, Key, _default
from unsgran.case.schema import SCHEMA, default_of
from unsgran.case.toml import dumps_toml
from unsgran.errors import CaseError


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
