"""Graded asphalt specimens: gradations and mass targets, the gradation check, clump delivery,
the mortar fill with voids and bonds. See ``docs/specimen.md``."""
