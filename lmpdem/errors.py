"""All lmpdem exceptions.

Every message names the bad value, the allowed range or the expected form, where the value
came from (a parameter, a file, a deck line), and what to do next. Classes subclass the
built-in exception a Python user would expect (``ValueError`` for bad input,
``RuntimeError`` for a failed run) so that generic handlers still work.
"""

from __future__ import annotations


class LmpdemError(Exception):
    """Base class of every error lmpdem raises on purpose."""


class InputError(LmpdemError, ValueError):
    """A parameter, configuration value or input file is outside what lmpdem accepts.

    Raised before any long work starts.
    """


class ConfigError(InputError):
    """A configuration file cannot be read, has unknown keys or values of the wrong type."""


class ImageError(InputError):
    """An image is missing, unreadable, corrupt or holds no usable particle."""


class GeometryError(InputError):
    """A shape, clump or mesh cannot be built from the given values (e.g. a mesh not closed)."""


class RenderError(LmpdemError, ValueError):
    """A deck template could not be rendered (missing value, unknown scene or template)."""


class RunFolderError(LmpdemError, RuntimeError):
    """A run folder exists and may not be overwritten, or is missing or incomplete."""


class NoRestartError(RunFolderError):
    """A run to resume has no restart file it can resume from."""


class EngineError(LmpdemError, RuntimeError):
    """LAMMPS failed while running a deck.

    Attributes:
        deck_line: the deck line LAMMPS was executing when it failed, if known.
        lammps_message: the error text LAMMPS printed.
        run_dir: the run folder, which has been marked failed.
    """

    def __init__(
        self,
        message: str,
        *,
        deck_line: str | None = None,
        lammps_message: str | None = None,
        run_dir: str | None = None,
    ) -> None:
        super().__init__(message)
        self.deck_line = deck_line
        self.lammps_message = lammps_message
        self.run_dir = run_dir


class PluginError(EngineError):
    """The lmpdem LAMMPS plugin is missing, failed to build or failed to load."""


class SchedulerError(LmpdemError, RuntimeError):
    """A batch scheduler refused a job, or its command failed."""
