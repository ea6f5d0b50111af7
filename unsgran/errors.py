"""Error types users can meet. Every message names the file, the field and the fix."""


class UnsgranError(Exception):
    """Base class of all errors unsgran raises on purpose."""


class MeshError(UnsgranError):
    """A mesh file or mesh array is unusable (degenerate, non-manifold, missing groups...)."""


class CaseError(UnsgranError):
    """A case file has an unknown key, a wrong type or an out-of-range value."""


class NumericalError(UnsgranError):
    """The run produced NaN, Inf or negative thickness and could not recover."""
