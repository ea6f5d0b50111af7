"""The solver's compiled passes and what they call per edge and per cell."""

# Before any of its modules compiles: the on-disk cache keyed to all kernel sources.
import unsgran.jit  # noqa: F401
