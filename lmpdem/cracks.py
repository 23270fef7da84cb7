"""Where bonds broke: the crack dump of the ``uniaxial`` and ``idt`` decks, read back, each
sphere given the loading at which it first lost a bond of each kind, and drawn (docs/cracks.md).

The deck (macro ``crack_dump`` in ``templates/macros.lmp.j2``) reads each sphere's bonds of
each kind at the start from two atomfiles written here from the data file
(:func:`initial_bond_files`; kinds are the data file's bond types, 1 mortar-mortar and 2
aggregate-mortar), counts them again with ``compute nbond/atom bond/type`` and dumps, at a
stated cadence, every sphere that has lost one: ``id type x y z radius v_lost_mm v_lost_am``
(a LAMMPS text ``dump custom``, which OVITO and ParaView open). The counts come from files, not
from the run's first step, so a segment resumed from a restart counts from the same start.

A broken mortar-mortar bond marks both its spheres in ``lost_mm``; an aggregate-mortar bond
its aggregate sphere and its mortar sphere in ``lost_am``: half the sum of a column over a frame
is the number of bonds of that kind broken by then.

Pure numpy and matplotlib: reads files, writes none.

Example:
    >>> text = initial_bond_files(
    ...     "x\\n\\nAtoms # bpm/sphere\\n\\n1 0 1 1 1 0 0 0\\n2 0 1 1 1 1 0 0\\n"
    ...     "3 0 2 1 1 2 0 0\\n\\nBonds\\n\\n1 1 1 2\\n2 2 2 3\\n")
    >>> text["bonds0.mortar_mortar.atom"].splitlines()[-3:]
    ['2', '1 1', '2 1']
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .logparse import read_dump_frames
from .specimen.datafile import atoms_table, bonds_table

#: the bond kinds: name, the data file's bond type, the deck's short name
KINDS = (("mortar_mortar", 1, "mm"), ("aggregate_mortar", 2, "am"))
LABELS = {"mortar_mortar": "mortar-mortar", "aggregate_mortar": "aggregate-mortar"}
DUMP = "cracks.dump"
#: the last frame with the loading at which each sphere first lost a bond of each kind
FINAL = "cracks_final.dump"
FIGURES = {"peak": "crack_peak.png", "end": "crack_end.png"}


def bonds0_file(kind: str) -> str:
    """The atomfile of each sphere's bonds of one kind at the start."""
    return f"bonds0.{kind}.atom"


def dump_file(segment: int) -> str:
    """The crack dump of a run segment: the first run's, then one per resumed segment."""
    return DUMP if segment == 0 else DUMP.replace(".dump", f".{segment}.dump")


def initial_bond_files(data: str) -> dict[str, str]:
    """Each sphere's bonds of each kind in the data file, as LAMMPS atomfiles (``variable
    NAME atomfile FILE``: a count line, then ``id value``; spheres without a bond of the kind
    are left out and read as 0, but for one line at least), by file name
    (:func:`bonds0_file`)."""
    ids = atoms_table(data)[:, 0].astype(np.int64)
    bonds = bonds_table(data)
    n = int(ids.max()) + 1 if len(ids) else 1
    files = {}
    for kind, btype, _ in KINDS:
        ends = bonds[bonds[:, 1] == btype][:, 2:].ravel()
        counts = np.bincount(ends, minlength=n)
        # an empty set reads as none at all (LAMMPS refuses it): then the first sphere's 0
        have = np.nonzero(counts)[0] if counts.any() else ids[:1]
        lines = [f"# lmpdem: each sphere's {LABELS[kind]} bonds (bond type {btype}) at the start",
                 str(len(have))] + [f"{i} {counts[i]}" for i in have]
        files[bonds0_file(kind)] = "\n".join(lines) + "\n"
    return files


@dataclass(frozen=True)
class CrackFrame:
    """One dump frame: the spheres that had lost a bond by ``step``."""

    step: int
    ids: np.ndarray
    types: np.ndarray
    xyz: np.ndarray
    lost: dict[str, np.ndarray]  # kind -> bonds of that kind lost per sphere


def read_frames(path: Path) -> list[CrackFrame]:
    """The frames of one crack dump (a frame cut short by a kill is left out)."""
    frames = []
    for step, cols, data in read_dump_frames(path):
        c = {name: data[:, i] for i, name in enumerate(cols)}
        frames.append(CrackFrame(step, c["id"].astype(np.int64), c["type"].astype(int),
                                 np.column_stack([c["x"], c["y"], c["z"]]),
                                 {k: np.rint(c[f"v_lost_{s}"]).astype(int) for k, _, s in KINDS}))
    return frames


def joined_frames(run_dir: Path, starts: list[tuple[int, int]]) -> list[CrackFrame]:
    """The frames of all segments joined as their curves are: ``starts`` lists (segment, the
    step it started from); each segment's frames before the next one's start, the last whole."""
    out: list[CrackFrame] = []
    for j, (segment, _) in enumerate(starts):
        path = run_dir / dump_file(segment)
        if not path.is_file():
            continue
        later = [s for _, s in starts[j + 1:]]
        out += [f for f in read_frames(path) if not later or f.step < min(later)]
    return out


def first_loss(frames: list[CrackFrame], steps: np.ndarray, loading: np.ndarray
               ) -> dict[str, dict[int, float]]:
    """Per kind, each sphere's loading (``loading`` against ``steps``, interpolated) at the
    first frame in which it had lost a bond of that kind."""
    first: dict[str, dict[int, float]] = {k: {} for k, _, _ in KINDS}
    for f in frames:
        at = float(np.interp(f.step, steps, loading))
        for kind in first:
            for i in f.ids[f.lost[kind] > 0]:
                first[kind].setdefault(int(i), at)
    return first


def frame_at(frames: list[CrackFrame], step: int) -> CrackFrame | None:
    """The last frame at or before ``step`` (None before the first)."""
    before = [f for f in frames if f.step <= step]
    return before[-1] if before else None


def broken_bonds(frame: CrackFrame) -> dict[str, int]:
    """The bonds of each kind broken by the frame (each marks its two spheres)."""
    return {k: int(frame.lost[k].sum()) // 2 for k, _, _ in KINDS}


def summary(frames: list[CrackFrame], peak_step: int, every_steps: int) -> dict[str, Any]:
    """The crack dump's numbers for result.json: frames, cadence, and per kind the spheres
    that had lost a bond and the bonds broken, at the peak and at the end."""
    out: dict[str, Any] = {"dump": DUMP, "final_dump": FINAL, "frames": len(frames),
                           "every_steps": every_steps}
    for name, f in (("peak", frame_at(frames, peak_step)), ("end", frames[-1] if frames else None)):
        if f is None:
            continue
        out[name] = {"step": f.step, "broken_bonds": broken_bonds(f),
                     "spheres": {k: int((f.lost[k] > 0).sum()) for k, _, _ in KINDS}}
    return out


def final_dump_text(frame: CrackFrame, first: dict[str, dict[int, float]], name: str) -> str:
    """The last frame as a one-frame text dump (OVITO, ParaView) with, per kind, the loading at
    which each sphere first lost a bond of it (``<name>_mm``, ``<name>_am``; -1: none)."""
    lo, hi = ((frame.xyz.min(axis=0), frame.xyz.max(axis=0)) if len(frame.ids)
              else (np.zeros(3), np.zeros(3)))
    cols = ["id", "type", "x", "y", "z", "lost_mm", "lost_am", f"{name}_mm", f"{name}_am"]
    lines = ["ITEM: TIMESTEP", str(frame.step), "ITEM: NUMBER OF ATOMS", str(len(frame.ids)),
             "ITEM: BOX BOUNDS mm mm mm"]
    lines += [f"{float(a):.17g} {float(b):.17g}" for a, b in zip(lo, hi, strict=True)]
    lines.append("ITEM: ATOMS " + " ".join(cols))
    for k, i in enumerate(frame.ids):
        at = [first[kind].get(int(i), -1.0) for kind, _, _ in KINDS]
        lines.append(f"{i} {frame.types[k]} {frame.xyz[k, 0]:.9g} {frame.xyz[k, 1]:.9g} "
                     f"{frame.xyz[k, 2]:.9g} {frame.lost['mortar_mortar'][k]} "
                     f"{frame.lost['aggregate_mortar'][k]} {at[0]:.9g} {at[1]:.9g}")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class View:
    """How a specimen is drawn: the projection's horizontal and vertical axes (0 x, 1 y,
    2 z), the cut's normal axis, the cut's centre and half width (m), the drawing's extent
    ((h_min, h_max), (v_min, v_max)) in m."""

    horizontal: int
    vertical: int
    cut_axis: int
    cut_centre_m: float
    cut_half_width_m: float
    extent_m: tuple[tuple[float, float], tuple[float, float]]


AXES = "xyz"


def crack_figure(frame: CrackFrame | None, first: dict[str, dict[int, float]], view: View, *,
                 loading_label: str, loading_scale: float, loading_range: tuple[float, float],
                 title: str) -> Any:
    """Four panels: the projection (every sphere that had lost a bond) and the central cut
    (those within the cut's half width), mortar-mortar and aggregate-mortar apart; each sphere
    coloured by the loading at which it first lost a bond of that kind (times
    ``loading_scale``, the colour scale over ``loading_range``: the first break to the end)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h, v, c = view.horizontal, view.vertical, view.cut_axis
    (h0, h1), (v0, v1) = view.extent_m
    aspect = (v1 - v0) / max(h1 - h0, 1e-12)
    fig, axes = plt.subplots(2, 2, figsize=(8.0, 1.0 + 6.4 * min(max(aspect, 0.5), 1.6) + 0.6),
                             squeeze=False)
    lo, hi = (v * loading_scale for v in loading_range)
    norm = matplotlib.colors.Normalize(lo, hi if hi > lo else lo + 1e-30)
    mappable = None
    for col, (kind, _, _) in enumerate(KINDS):
        for row in (0, 1):
            ax = axes[row, col]
            n = 0
            if frame is not None:
                sel = frame.lost[kind] > 0
                if row == 1:
                    sel &= np.abs(frame.xyz[:, c] - view.cut_centre_m) < view.cut_half_width_m
                ids, xyz = frame.ids[sel], frame.xyz[sel]
                at = np.array([first[kind].get(int(i), np.nan) for i in ids]) * loading_scale
                order = np.argsort(-at)  # the latest first: the earliest drawn on top
                n = int(sel.sum())
                if n:
                    mappable = ax.scatter(xyz[order, h] * 1e3, xyz[order, v] * 1e3, c=at[order],
                                          s=8, cmap="viridis", norm=norm, linewidths=0)
            centre = f" - {view.cut_centre_m * 1e3:.3g}" if view.cut_centre_m else ""
            where = ("projection" if row == 0 else
                     f"cut |{AXES[c]}{centre}| < {view.cut_half_width_m * 1e3:.3g} mm")
            ax.set_title(f"{LABELS[kind]}, {where}: {n} spheres", fontsize=8)
            ax.set_xlim(h0 * 1e3, h1 * 1e3)
            ax.set_ylim(v0 * 1e3, v1 * 1e3)
            ax.set_aspect("equal")
            ax.set_xlabel(f"{AXES[h]} (mm)", fontsize=8)
            ax.set_ylabel(f"{AXES[v]} (mm)", fontsize=8)
            ax.tick_params(labelsize=7)
    if mappable is None:
        mappable = matplotlib.cm.ScalarMappable(norm=norm, cmap="viridis")
    fig.colorbar(mappable, ax=axes, shrink=0.8, label=loading_label)
    fig.suptitle(title, fontsize=9)
    return fig


def crack_outputs(frames: list[CrackFrame], steps: np.ndarray, loading: np.ndarray,
                  peak_step: int, view: View, *, every_steps: int, loading_name: str,
                  loading_label: str, loading_scale: float, what: str
                  ) -> tuple[dict[str, Any], dict[str, str], dict[str, Any]]:
    """What a scene's ``analyze()`` adds from its crack dump: the values (:func:`summary`),
    the files (:data:`FINAL`) and the figures (:data:`FIGURES`: at the peak, at the end)."""
    values = summary(frames, peak_step, every_steps)
    if not frames:
        return values, {}, {}
    first = first_loss(frames, steps, loading)
    broke = [v for kind in first.values() for v in kind.values()]
    span = (min(broke), float(np.max(loading))) if broke else (0.0, float(np.max(loading)))
    figures = {}
    for name, frame in (("peak", frame_at(frames, peak_step)), ("end", frames[-1])):
        at = float(np.interp(frame.step, steps, loading)) if frame else 0.0
        figures[FIGURES[name]] = crack_figure(
            frame, first, view, loading_label=loading_label, loading_scale=loading_scale,
            loading_range=span, title=f"{what}: bonds broken by the {name} (step "
            f"{frame.step if frame else 0}; {loading_label} {at * loading_scale:.4g})")
    return values, {FINAL: final_dump_text(frames[-1], first, loading_name)}, figures
