"""The paper's chute profiles: inclination Θ(s) along the arclength s, and the bed curve.

Vollmöller (2004), section 4.1: a slope of constant inclination Θ0, a transition in
which Θ falls linearly to 0, and a horizontal runout. The bed curve is
X(s) = ∫0^s cos Θ ds', Z(s) = -∫0^s sin Θ ds' (docs/physics.md, "Geometry: one frame per triangle").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from unsgran.mesh.raw import RawMesh


@dataclass(frozen=True)
class ChuteProfile:
    """Piecewise inclination: Θ0 up to ``transition_start``, linear to 0, then 0.

    Attributes
    ----------
    theta0_deg : inclination of the slope [degrees].
    transition_start, transition_end : arclengths s [m] where Θ starts and stops falling.
    """

    theta0_deg: float
    transition_start: float
    transition_end: float

    def __post_init__(self) -> None:
        if not 0.0 <= self.theta0_deg < 90.0:
            raise ValueError(f"theta0_deg must be in [0, 90), got {self.theta0_deg}")
        if self.transition_end < self.transition_start:
            raise ValueError(
                f"transition_end ({self.transition_end}) is before transition_start ({self.transition_start})"
            )

    @property
    def theta0(self) -> float:
        """Inclination of the slope [rad]."""
        return float(np.radians(self.theta0_deg))

    def theta(self, s: np.ndarray | float) -> np.ndarray:
        """Inclination Θ(s) [rad] at arclength s [m] (positive: bed descends towards +x)."""
        return self.theta0 * (1.0 - self._transition_fraction(np.asarray(s, float)))

    def xz(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Bed curve (X(s), Z(s)) [m] at arclength s [m], in closed form.

        On the slope and the runout the curve is straight. In the transition Θ is linear
        in s, so the chord from the transition start to s points along the mean angle
        Θm = (Θ0 + Θ(s))/2 and has length (s - start)·sinc(δ) with δ = (Θ0 - Θ(s))/2:
        this is the sin/cos difference of the integrals written so that it stays exact
        when the slope of Θ tends to 0 (no division by dΘ/ds).
        """
        s = np.asarray(s, float)
        a, b = self.transition_start, self.transition_end
        on_slope = np.minimum(s, a)  # negative s extrapolates the slope upwards
        in_transition = np.clip(s, a, b) - a
        on_runout = np.maximum(s - b, 0.0)

        theta_s = self.theta(np.clip(s, a, b))
        mean = 0.5 * (self.theta0 + theta_s)
        chord = in_transition * np.sinc(0.5 * (self.theta0 - theta_s) / np.pi)
        x = on_slope * np.cos(self.theta0) + chord * np.cos(mean) + on_runout
        z = -on_slope * np.sin(self.theta0) - chord * np.sin(mean)
        return x, z

    def _transition_fraction(self, s: np.ndarray) -> np.ndarray:
        """0 on the slope, 1 on the runout, linear in between."""
        length = self.transition_end - self.transition_start
        if length == 0.0:
            return (s > self.transition_start).astype(float)
        return np.clip((s - self.transition_start) / length, 0.0, 1.0)


#: The paper's two profiles: problem I (also III, V) and problem II (also IV).
PROFILES: dict[str, ChuteProfile] = {
    "I": ChuteProfile(theta0_deg=31.4, transition_start=1.0, transition_end=1.05),
    "II": ChuteProfile(theta0_deg=40.0, transition_start=0.8, transition_end=0.95),
}

#: Which profile each of the paper's five problems uses (section 4).
PROBLEM_PROFILE = {"I": "I", "II": "II", "III": "I", "IV": "II", "V": "I"}


def profile_for(problem: str) -> ChuteProfile:
    """The chute profile of one of the paper's problems ``"I"`` ... ``"V"``."""
    try:
        return PROFILES[PROBLEM_PROFILE[problem]]
    except KeyError:
        raise ValueError(
            f"unknown problem {problem!r}; the paper's problems are {sorted(PROBLEM_PROFILE)}"
        ) from None


def map_to_chute(raw: RawMesh, profile: ChuteProfile) -> RawMesh:
    """Bend a flat mesh in parameter space onto the chute.

    Parameters
    ----------
    raw : mesh whose node x coordinate is the arclength s [m] and y the cross-slope
        coordinate [m]; its z is ignored.
    profile : the chute's inclination profile.

    Returns
    -------
    A copy with nodes (X(s), y, Z(s)) [m] and the arclength kept as node data ``"s"``
    (the paper's x, in which its initial conditions are written). X is increasing in s, so
    triangles that were CCW in (s, y) stay CCW seen from above.
    """
    x, z = profile.xz(raw.nodes[:, 0])
    nodes = np.column_stack([x, raw.nodes[:, 1], z])
    node_data = dict(raw.node_data)
    node_data["s"] = raw.nodes[:, 0].astype(float).copy()
    return dataclasses.replace(raw, nodes=nodes, node_data=node_data, source=f"{raw.source} on {profile}")
