"""The scenes lmpdem can run, by name."""

from __future__ import annotations

from ..errors import InputError
from .base import Prepared, Scene
from .compaction import CompactionParams, CompactionScene
from .biaxial import BiaxialParams, BiaxialScene
from .pour import PourParams, PourScene
from .specimen import SpecimenParams, SpecimenScene
from .triaxial import TriaxialParams, TriaxialScene

SCENES: dict[str, type[Scene]] = {cls.name: cls for cls in (PourScene, CompactionScene,
                                                          SpecimenScene, TriaxialScene,
                                                          BiaxialScene)}


def get_scene(name: str) -> Scene:
    """The scene called ``name``; an unknown name lists the known ones."""
    try:
        return SCENES[name]()
    except KeyError:
        raise InputError(f"unknown scene {name!r}; the scenes are: {', '.join(sorted(SCENES))}.") from None


__all__ = ["SCENES", "Prepared", "Scene", "get_scene", "PourParams", "PourScene",
           "TriaxialParams", "TriaxialScene", "BiaxialParams", "BiaxialScene"]
