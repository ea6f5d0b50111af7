"""The physics of the flow: rheologies, earth pressure, pore pressure, sources, entrainment."""

# Before any of its modules compiles: the on-disk cache keyed to all kernel sources.
import unsgran.jit  # noqa: F401
