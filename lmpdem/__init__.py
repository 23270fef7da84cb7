"""lmpdem: virtual asphalt-mixture specimens and virtual laboratory tests on LAMMPS."""

__version__ = "0.1.0"
