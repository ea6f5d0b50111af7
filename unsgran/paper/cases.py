"""The paper's five test problems (Vollmöller 2004, section 4) as case dictionaries.

Each :class:`Problem` holds one setup of sections 4.1-4.2: the chute (flume or plane,
profile I or II, the obelisk of problem IV as a hole or a bump), the initial thickness
as a formula of the arclength ``s`` (the paper's x) and the cross-slope ``y`` [m], the
material of Table 1 and the output times. :func:`case_dict` turns one into a case for
:meth:`unsgran.case.Case.from_dict`; :func:`example_toml` gives the text of
``examples/paper/problem_*.toml`` (the same dictionaries at the paper's resolution).

Readings of the paper taken here (docs/paper-reproduction.md says why):

- Problems III-V: the cap is ``h0 (1 - (s - sc)^2/0.01 - y^2/0.0049)`` where that is
  positive. The paper prints the support as ``(x - xc)^2/0.01 - (y - yc)^2/0.0049 < 1``;
  an ellipse needs ``+``, and with the formula clipped at 0 the sign does not matter.
- Problem IV: the obelisk's faces (ground s ∈ [0.465, 0.535] × y ∈ [-0.035, 0.035]) put
  its centre at (0.5, 0), not at the printed (0.2, 0), which is the cap's centre.
- Earth pressure: Savage-Hutter active/passive k (the paper discusses k_a/p for problem I).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unsgran.case import dumps_toml
from unsgran.geometry import DEFAULT_FLUME_SIZE, DEFAULT_PLANE_SIZE

SCHEMES = ("wave-propagation", "fractional-step")
SCHEME_LABELS = {"wave-propagation": "WP", "fractional-step": "FS"}

# Coarse edge lengths [m] of the quick mode: the twelve runs then take about a minute.
QUICK_SIZE = {"flume": 0.012, "plane": 0.03}
PAPER_SIZE = {"flume": DEFAULT_FLUME_SIZE, "plane": DEFAULT_PLANE_SIZE}
HALF_WIDTH = {"flume": 0.1, "plane": 0.3}  # [m]

# The initial wedge of problems I and II (section 4.1), in s [m]; h [m].
_WEDGE = "0.879897 * sin(pi * (s - 0.58)) - 0.3 * sin(2 * pi * (s - 0.58))"
_WEDGE_SUPPORT = "(s >= 0.58) & (s <= 0.635)"


def _cap(h0: float, sc: float) -> str:
    """The elliptic cap of problems III-V centred at (sc, 0), clipped at 0 by the solver."""
    return f"{h0!r} * (1 - (s - {sc!r})**2 / 0.01 - y**2 / 0.0049)"


# Not in the paper: k blends from 1 at no deformation to its active/passive limit at
# |div u| = 100/s; with the sharp switch or a rate of 1/s the deposits do not come to
# rest, and at 30/s problem II at the paper's resolution still creeps
# (docs/paper-reproduction.md, "Earth pressure: the blend rate").
EARTH_PRESSURE_RATE = 100.0
# At rest: at most 0.1 % of the volume moves faster than 1 mm/s, thin films included
# (pore-fluid drag slows a saturated deposit exponentially, never to exactly 0).
REST_SPEED = 1e-3
REST_FRACTION = 1e-3

DRY = {  # Table 1, dry granular flow
    "model": "savage-hutter",
    "phi_bed": 29.0,
    "phi_int": 40.0,
    "earth_pressure": "savage-hutter",
    "earth_pressure_rate": EARTH_PRESSURE_RATE,
    "density": 1600.0,
}
SATURATED = {  # Table 1, fluid-saturated granular flow
    "model": "iverson-denlinger",
    "preset": "paper-saturated",
    "phi_bed": 28.0,
    "phi_int": 42.0,
    "earth_pressure": "savage-hutter",
    "earth_pressure_rate": EARTH_PRESSURE_RATE,
    "density": 2000.0,
    "solid_density": 2700.0,
    "fluid_density": 1200.0,
    "fluid_fraction": 0.4,
    "fluid_viscosity": 0.1,
    "diffusivity": 1e-4,
    "pore_pressure_ratio": 0.9,
    "pore_pressure_transport": "pressure",
}


@dataclass(frozen=True)
class Problem:
    """One of the paper's test problems.

    key : run name ("I", "II", "III", "IV", "IV-bump", "V"); also the output folder.
    paper : the paper's problem number ("I" ... "V").
    title : one-line description.
    kind : "flume" (y ∈ [-0.1, 0.1]) or "plane" (y ∈ [-0.3, 0.3]).
    profile : chute profile "I" (31.4°, transition 1.0-1.05) or "II" (40°, 0.8-0.95).
    obelisk : None, "hole" (a wall) or "bump" (a bed offset) — problem IV only.
    release : initial bed-normal thickness [m] as a formula of s and y [m].
    stated_volume_cm3 : the volume the paper states [cm³].
    material : the [material] table.
    end : end time [s] (the runs stop earlier when everything is at rest): 8 s for I-III,
        10 s for IV and IV-bump, 12 s for V, long enough for the wave-propagation deposits
        that come to rest at the paper's resolution (IV-bump last, at 6.70 s) and for the
        films that slide on to reach their deposit.
    output_interval : time between outputs [s].
    slices : the time slices [s] of the figures.
    """

    key: str
    paper: str
    title: str
    kind: str
    profile: str
    obelisk: str | None
    release: str
    stated_volume_cm3: float
    material: dict[str, Any] = field(default_factory=lambda: dict(DRY))
    end: float = 4.0
    output_interval: float = 0.05
    slices: tuple[float, ...] = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0)

    @property
    def half_width(self) -> float:
        """Half the chute width [m]."""
        return HALF_WIDTH[self.kind]

    @property
    def mesh_name(self) -> str:
        """Stem of the mesh file (problems sharing a chute share the mesh)."""
        return f"{self.kind}_{self.profile}" + (f"_{self.obelisk}" if self.obelisk else "")


PROBLEMS: dict[str, Problem] = {
    p.key: p
    for p in (
        Problem(
            key="I",
            paper="I",
            title="dry wedge, 290 cm³, rectangular flume, 31.4°",
            kind="flume",
            profile="I",
            obelisk=None,
            release=f"where({_WEDGE_SUPPORT}, {_WEDGE}, 0.0)",
            stated_volume_cm3=290.0,
            slices=(0.0, 0.2, 0.4, 0.53, 0.8, 1.0, 1.5, 2.0),
            end=8.0,
        ),
        Problem(
            key="II",
            paper="II",
            title="dry wedge ×5, 1500 cm³, rectangular flume, 40° (travelling shock)",
            kind="flume",
            profile="II",
            obelisk=None,
            release=f"where({_WEDGE_SUPPORT}, 5 * ({_WEDGE}), 0.0)",
            stated_volume_cm3=1500.0,
            output_interval=0.025,
            slices=tuple(round(0.1 * k, 1) for k in range(20)),
            end=8.0,
        ),
        Problem(
            key="III",
            paper="III",
            title="dry cap, 290 cm³, inclined plane, 31.4°",
            kind="plane",
            profile="I",
            obelisk=None,
            release=_cap(0.0265, 0.59),
            stated_volume_cm3=290.0,
            end=8.0,
        ),
        Problem(
            key="IV",
            paper="IV",
            title="dry cap, 800 cm³, inclined plane, 40°, obelisk as a hole (wall)",
            kind="plane",
            profile="II",
            obelisk="hole",
            release=_cap(0.07, 0.2),
            stated_volume_cm3=800.0,
            slices=(0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.5),
            end=10.0,
        ),
        Problem(
            key="IV-bump",
            paper="IV",
            title="dry cap, 800 cm³, inclined plane, 40°, obelisk as a bed bump",
            kind="plane",
            profile="II",
            obelisk="bump",
            release=_cap(0.07, 0.2),
            stated_volume_cm3=800.0,
            slices=(0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.5),
            end=10.0,
        ),
        Problem(
            key="V",
            paper="V",
            title="saturated cap (λ0 = 0.9), 290 cm³, inclined plane, 31.4°",
            kind="plane",
            profile="I",
            obelisk=None,
            release=_cap(0.0265, 0.59),
            stated_volume_cm3=290.0,
            material=dict(SATURATED),
            end=12.0,
        ),
    )
}


def mesh_size(problem: Problem, quick: bool) -> float:
    """Target triangle edge length [m]: the paper's 400 × 100 resolution, or coarse."""
    return (QUICK_SIZE if quick else PAPER_SIZE)[problem.kind]


def boundaries(problem: Problem) -> dict[str, str]:
    """Open at s = 0 and s = 2.2, walls at the sides (and around the obelisk hole)."""
    kinds = {"upslope": "open", "downslope": "open", "side": "wall"}
    if problem.obelisk == "hole":
        kinds["obelisk"] = "wall"
    return kinds


def case_dict(
    problem: Problem | str,
    scheme: str,
    mesh_dir: str | Path,
    quick: bool = False,
    size: float | None = None,
    order: int = 1,
) -> dict[str, dict[str, Any]]:
    """The case of one problem and scheme, for :meth:`unsgran.case.Case.from_dict`.

    Parameters
    ----------
    problem : a :class:`Problem` or its key.
    scheme : "wave-propagation" or "fractional-step".
    mesh_dir : folder of the mesh files (built there on first use).
    quick : coarse meshes (see ``QUICK_SIZE``) instead of the paper's resolution.
    size : explicit target edge length [m] (overrides ``quick``; the grid study).
    order : 1, or 2 (limited linear reconstruction and Heun; the order comparison).
    """
    p = PROBLEMS[problem] if isinstance(problem, str) else problem
    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; choose from {SCHEMES}")
    size = mesh_size(p, quick) if size is None else size
    build: dict[str, Any] = {"kind": p.kind, "problem": p.profile, "size": size}
    if p.obelisk:
        build["obelisk"] = p.obelisk
    return {
        "mesh": {"file": str(Path(mesh_dir) / f"{p.mesh_name}_{size:g}.msh"), "build": build},
        "release": {"expression": p.release},
        "material": dict(p.material),
        "numerics": {
            "scheme": scheme,
            "riemann": "hllc",
            "cfl": 0.9,
            "rest_speed": REST_SPEED,
            "rest_fraction": REST_FRACTION,
            **({"order": order} if order != 1 else {}),
        },
        "time": {"end": p.end, "output_interval": p.output_interval, "stop_at_rest": True},
        # the paper's eqs. (3)-(4) have the cross-slope internal friction, dry (lambda = 0) or not
        "physics": {"internal_friction": True},
        "boundaries": boundaries(p),
    }


def structured_flume_case(scheme: str, mesh_file: str | Path) -> dict[str, dict[str, Any]]:
    """Problem I on a structured flume mesh (groups west/east open, south/north walls)."""
    case = case_dict("I", scheme, Path(mesh_file).parent)
    case["mesh"] = {"file": str(mesh_file)}
    case["boundaries"] = {"west": "open", "east": "open", "south": "wall", "north": "wall"}
    return case


def example_toml(problem: Problem | str) -> str:
    """Text of ``examples/paper/problem_<key>.toml``: the wave-propagation case at the
    paper's resolution (the builders' default size), meshes in ``meshes/paper/``."""
    p = PROBLEMS[problem] if isinstance(problem, str) else problem
    case = case_dict(p, "wave-propagation", "../../meshes/paper")
    del case["mesh"]["build"]["size"]  # the builder's default is the paper's resolution
    case["mesh"]["file"] = f"../../meshes/paper/{p.mesh_name}.msh"
    head = [
        f"# Vollmöller (2004) problem {p.paper}: {p.title}.",
        f"# Stated volume {p.stated_volume_cm3:g} cm³; the formula below integrates to "
        f"{exact_volume_cm3(p):.1f} cm³.",
        "# Generated by unsgran.paper.cases.example_toml; `unsgran paper` runs it with both schemes.",
        '# For the reference scheme set [numerics] scheme = "fractional-step".',
        "",
    ]
    return "\n".join(head) + dumps_toml(case)


def exact_volume_cm3(problem: Problem | str) -> float:
    """The integral of the initial-thickness formula over the chute [cm³], in closed form.

    Wedge (I, II): width · ∫ (a sin(πu) − b sin(2πu)) du over u ∈ [0, 0.055], times 5
    for II. Cap (III-V): an elliptic paraboloid, π a b h0 / 2 with semi-axes a = 0.1 m,
    b = 0.07 m.
    """
    p = PROBLEMS[problem] if isinstance(problem, str) else problem
    if p.kind == "flume":
        a, b, length = 0.879897, 0.3, 0.055
        area = a / math.pi * (1 - math.cos(math.pi * length)) - b / (2 * math.pi) * (
            1 - math.cos(2 * math.pi * length)
        )
        factor = 5.0 if p.paper == "II" else 1.0
        return 1e6 * factor * area * 2 * p.half_width
    h0 = 0.07 if p.paper == "IV" else 0.0265
    return 1e6 * math.pi * 0.1 * 0.07 * h0 / 2


def example_path(root: str | Path, problem: Problem | str) -> Path:
    """``<root>/examples/paper/problem_<key>.toml`` (IV-bump -> problem_IV_bump.toml)."""
    key = problem if isinstance(problem, str) else problem.key
    return Path(root) / "examples" / "paper" / f"problem_{key.replace('-', '_')}.toml"


# Problems whose runs are repeated at second order (the first- vs second-order comparison).
ORDER_PROBLEMS = ("I", "II")
# Grid study of problem I: the edge length times these factors (1.0 is the main run).
GRID_FACTORS = (2.0, math.sqrt(2.0), 1.0)
# Structured-diagonal flume of the orientation check: quads along s × across (the paper's
# 400 × 100 grid in full mode; about the quick unstructured mesh's triangle count else).
STRUCTURED_QUADS = {False: (400, 100), True: (120, 30)}
