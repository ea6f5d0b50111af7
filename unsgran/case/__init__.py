"""Case files: TOML in, a validated and fully resolved :class:`Case` out.

Every key is declared once in :data:`SCHEMA` with its type, default and meaning; a key
that chooses among the names of a plug-in registry (rheologies, Riemann solvers, ...)
takes them from the registry, and a key whose default a solver dataclass declares
(:class:`~unsgran.numerics.options.Numerics`, the materials, ...) takes it from the
dataclass. Unknown keys, wrong types and out-of-range values raise :class:`CaseError`
naming the file, the key, what was expected and how to fix it. ``Case.to_toml()`` gives
the resolved case (defaults filled in), which every result file carries.

The package: :mod:`~unsgran.case.keys` (what a key accepts, its checks),
:mod:`~unsgran.case.schema` (every key, and the reference docs/case-file.md is made of),
:mod:`~unsgran.case.resolve` (:class:`Case`: a file checked and resolved) and
:mod:`~unsgran.case.toml` (the resolved case written back).
"""

from unsgran.case.keys import (
    ANIMATIONS,
    NUM,
    OUTPUT_VARIABLES,
    RASTER_GRIDS,
    REQUIRED,
    Declared,
    Key,
    choices_of,
)
from unsgran.case.resolve import (
    DRY_PRESET_KEYS,
    ID_KEYS,
    MATERIAL_FIELDS,
    MAX_OUTPUTS,
    Case,
    _resolve_section,
)
from unsgran.case.schema import SCHEMA, default_of, schema_markdown
from unsgran.case.toml import dumps_toml

__all__ = [
    "ANIMATIONS",
    "DRY_PRESET_KEYS",
    "ID_KEYS",
    "MATERIAL_FIELDS",
    "MAX_OUTPUTS",
    "NUM",
    "OUTPUT_VARIABLES",
    "RASTER_GRIDS",
    "REQUIRED",
    "SCHEMA",
    "Case",
    "Declared",
    "Key",
    "_resolve_section",
    "choices_of",
    "default_of",
    "dumps_toml",
    "schema_markdown",
]
