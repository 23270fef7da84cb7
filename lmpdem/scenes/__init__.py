"""The scenes lmpdem can run, by name."""

from __future__ import annotations

from ..errors import InputError
from .base import Prepared, Scene
from .biaxial import BiaxialParams, BiaxialScene
from .compaction import CompactionParams, CompactionScene
from .creep import CreepParams, CreepScene
from .dynamic_modulus import DynamicModulusParams, DynamicModulusScene
from .idt import IdtParams, IdtScene
from .pour import PourParams, PourScene
from .specimen import SpecimenParams, SpecimenScene
from .triaxial import TriaxialParams, TriaxialScene
from .uniaxial import UniaxialParams, UniaxialScene

SCENES: dict[str, type[Scene]] = {cls.name: cls for cls in (
    PourScene, CompactionScene, SpecimenScene, TriaxialScene, BiaxialScene, UniaxialScene,
    CreepScene, DynamicModulusScene, IdtScene)}


def get_scene(name: str) -> Scene:
    """The scene called ``name``; an unknown name lists the known ones."""
    try:
        return SCENES[name]()
    except KeyError:
        raise InputError(f"unknown scene {name!r}; the scenes are: "
                         f"{', '.join(sorted(SCENES))}.") from None


__all__ = ["SCENES", "Prepared", "Scene", "get_scene", "PourParams", "PourScene",
           "CompactionParams", "CompactionScene", "SpecimenParams", "SpecimenScene",
           "TriaxialParams", "TriaxialScene", "BiaxialParams", "BiaxialScene",
           "UniaxialParams", "UniaxialScene", "CreepParams", "CreepScene",
           "DynamicModulusParams", "DynamicModulusScene", "IdtParams", "IdtScene"]
