"""Error types users can meet. Every message names the file, the field and the fix."""


class UnsgranError(Exception):
    """Base class of all errors unsgran raises on purpose."""


class MeshError(UnsgranError):
    """A mesh file or mesh array is unusable (degenerate, non-manifold, missing groups...)."""


class CaseError(UnsgranError):
    """A case file has an unknown key, a wrong type or an out-of-range value."""


class NumericalError(UnsgranError):
    """The run produced NaN, Inf or negative thickness and could not recover.

    ``dt`` [s] is the time step that failed, when the raiser knows it (the runner then
    retries with fractions of it); ``cells`` the ids of the offending cells.
    """

    def __init__(self, message: str, dt: float | None = None, cells: tuple[int, ...] = ()):
        super().__init__(message)
        self.dt = dt
        self.cells = tuple(cells)


class CheckpointError(UnsgranError):
    """A checkpoint is missing, unreadable, or belongs to another case or mesh."""


class OutputError(UnsgranError):
    """The output folder cannot be used: another run holds it, it is a file, or a write
    failed (a full disk, no permission); the message says what was kept."""


class RunInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a run after a whole step; its outputs so far were saved.

    A ``KeyboardInterrupt`` (not an :class:`UnsgranError`) on purpose: like Ctrl-C it must
    not be swallowed by ``except Exception`` in code that runs many cases. ``exit_code``
    is the shell convention 128 + signal number (130 for SIGINT, 143 for SIGTERM), which
    ``unsgran run`` exits with.
    """

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.signum = signum
        self.exit_code = 128 + signum


class MissingExtra(UnsgranError, ImportError):
    """A feature needs an optional package that is not installed; the message names the
    extra that brings it and the pip command (raised by :func:`unsgran._extras.require`).

    Also an ``ImportError``, so code that treats a feature as optional with
    ``except ImportError`` keeps working. ``name`` is the missing module, ``extra`` the
    extra and ``feature`` what asked for it.
    """

    def __init__(self, message: str, name: str, extra: str, feature: str):
        super().__init__(message)
        self.name = name
        self.extra = extra
        self.feature = feature

    def __reduce__(self):  # whole across processes (paper runs, ensemble members on dask)
        return type(self), (str(self), self.name, self.extra, self.feature)
