"""The members of an ensemble: sampled parameter values -> resolved cases -> output folders.

Sampling is pure (no I/O): :func:`grid_points` is the full-factorial product of the
variations' values, :func:`lhs_points` a Latin-hypercube sample (each of the ``n`` equal
strata of every range holds exactly one member; ``numpy.random.default_rng(seed)``). A
member's case is the ensemble file's case with its values set *before* resolution, so
derived defaults follow (``phi_int`` defaults to the member's ``phi_bed``). Its output
folder is named by the SHA-256 of the resolved case TOML (what ``result.nc`` stores).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from unsgran.case import Case
from unsgran.ensemble.spec import EnsembleError, EnsembleSpec
from unsgran.errors import CaseError

#: Hex digits of the case hash in a member's folder name.
DIGEST_LENGTH = 16


@dataclass(frozen=True)
class Member:
    """One run of the ensemble."""

    index: int  # 0-based position in the sample
    values: dict[str, float]  # "section.key" -> value, in the key's units
    case: Case  # resolved
    digest: str  # hash of case.to_toml()

    @property
    def folder_name(self) -> str:
        return f"member-{self.digest}"


def grid_points(spec: EnsembleSpec) -> list[tuple[float, ...]]:
    """Every combination of the variations' values (the first key varies slowest)."""
    return list(itertools.product(*(v.values for v in spec.variations)))


def lhs_points(spec: EnsembleSpec) -> list[tuple[float, ...]]:
    """``spec.members`` Latin-hypercube points over the variations' ranges.

    Per variation, the range [lo, hi] is cut into ``n`` equal strata and a random
    permutation assigns one stratum to each member, which takes a uniform point in it.
    The same ``seed`` gives the same points.
    """
    n = int(spec.members)
    rng = np.random.default_rng(spec.seed)
    columns = []
    for v in spec.variations:
        lo, hi = v.bounds
        u = (rng.permutation(n) + rng.random(n)) / n
        columns.append(lo + (hi - lo) * u)
    return [tuple(float(c[i]) for c in columns) for i in range(n)]


def sample_points(spec: EnsembleSpec) -> list[tuple[float, ...]]:
    return lhs_points(spec) if spec.sample == "lhs" else grid_points(spec)


def case_digest(case: Case) -> str:
    """Hash naming a member's folder: SHA-256 of the resolved case TOML, shortened."""
    return hashlib.sha256(case.to_toml().encode()).hexdigest()[:DIGEST_LENGTH]


def plan_members(data: dict, base_dir: Path, source: str, spec: EnsembleSpec) -> list[Member]:
    """Resolve every member's case (CaseError naming the member if one is invalid).

    ``data`` is the case file's tables without ``[ensemble]``; ``base_dir`` the folder its
    relative paths start from.
    """
    members = []
    seen: dict[str, int] = {}
    for index, point in enumerate(sample_points(spec)):
        values = {
            v.key: (int(x) if v.integer else float(x)) for v, x in zip(spec.variations, point, strict=True)
        }
        given = copy.deepcopy(data)
        for key, value in values.items():
            section, name = key.split(".")
            table = given.setdefault(section, {})
            if not isinstance(table, dict):
                raise EnsembleError(f"{source}: [{section}] must be a table")
            table[name] = value
        label = ", ".join(f"{k} = {x:g}" for k, x in values.items())
        try:
            case = Case.from_dict(given, base_dir=base_dir, source=source)
        except CaseError as err:
            raise EnsembleError(
                f"ensemble member {index} ({label}) is not a valid case: {err}; narrow the --vary range"
            ) from None
        digest = case_digest(case)
        if digest in seen:
            raise EnsembleError(f"{source}: members {seen[digest]} and {index} ({label}) are the same case")
        seen[digest] = index
        members.append(Member(index, values, case, digest))
    return members
