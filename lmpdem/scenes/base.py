"""What a scene is: parameters -> an in-memory deck and its files -> (after the run) a result.

A scene never writes files and never runs LAMMPS; :mod:`lmpdem.runner` does both.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from ..engine import RunOutput
from ..params import Params
from ..timestep import TimestepChoice


@dataclass
class Prepared:
    """A scene ready to be written: the deck text, the other files it reads, and what was
    derived on the way (time step, geometry) for the manifest."""

    deck: str
    timestep: TimestepChoice
    files: dict[str, str | bytes] = field(default_factory=dict)
    derived: dict[str, Any] = field(default_factory=dict)


class Scene:
    """Base class of scenes; subclasses set the class attributes and the two methods."""

    name: ClassVar[str]
    summary: ClassVar[str]
    Params: ClassVar[type[Params]]
    #: thermo column shown beside the progress bar
    progress_key: ClassVar[str | None] = None

    def params(self, params: Params) -> Any:
        """``params`` as this scene's own parameter class (validated again if it was another)."""
        return params if isinstance(params, self.Params) else self.Params(**params.to_dict())

    def prepare(self, params: Params) -> Prepared:  # pragma: no cover - abstract
        raise NotImplementedError

    def analyze(self, run_dir: Path, output: RunOutput, prepared: Prepared,
                params: Params) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError
