"""Every case-file key, declared once (:data:`SCHEMA`), and the Markdown reference of them
that docs/case-file.md is generated from (:func:`schema_markdown`)."""

from __future__ import annotations

from typing import Any

from unsgran.boundary_kinds import BOUNDARY_KINDS, DEFAULT_KIND
from unsgran.case.keys import (
    ANIMATIONS,
    NUM,
    RASTER_GRIDS,
    REQUIRED,
    Declared,
    Key,
    _angle,
    _cfl,
    _default,
    _fraction,
    _iso_time,
    _non_negative,
    _non_negative_depth,
    _non_negative_thickness,
    _one_of,
    _positive,
    _registered,
    _small_thickness,
    _times,
    _variables,
    choices_of,
)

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


def default_of(section: str, key: str) -> Any:
    """The default of ``[section] key`` (None if it has none)."""
    default = _default(SCHEMA[section][key])
    return None if default is REQUIRED else default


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
