"""Render scene decks from the Jinja2 templates in ``templates/`` (shipped in the package).
Pure: nothing is written.

Templates use ``StrictUndefined``, so a value the scene forgot fails here, at render time,
not in LAMMPS. Every scene template extends ``base.lmp.j2`` and fills only the blocks it uses.

Example:
    >>> text = render("base.lmp.j2", {"scene": "empty", "title": "nothing", "lmpdem_version": "0"})
    >>> text.splitlines()[0]
    '# lmpdem 0, scene empty: nothing'
"""

from __future__ import annotations

import os
import shlex
from functools import lru_cache
from pathlib import Path
from typing import Any

import jinja2

from .errors import RenderError
from .resources import package_dir


def templates_dir() -> Path:
    """The folder of deck templates: the package's own (``lmpdem.templates``), or the folder
    ``LMPDEM_TEMPLATES`` names."""
    if "LMPDEM_TEMPLATES" not in os.environ:
        return package_dir("templates")
    p = Path(os.environ["LMPDEM_TEMPLATES"])
    if not p.is_dir():
        raise RenderError(f"LMPDEM_TEMPLATES = {p} is not a folder; unset it to use the "
                          "templates that ship with lmpdem.")
    return p


def _fmt(value: Any) -> str:
    """Numbers in full precision (repr), so decks reproduce the Python values exactly."""
    if isinstance(value, float):
        return repr(value)
    return str(value)


@lru_cache(maxsize=4)
def _environment(folder: str) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(folder),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["num"] = _fmt
    env.filters["q"] = lambda v: shlex.quote(str(v))
    return env


def render(template: str, context: dict[str, Any]) -> str:
    """Render ``template`` with ``context``; a missing value raises :class:`RenderError`."""
    env = _environment(str(templates_dir()))
    try:
        text = env.get_template(template).render(**context)
    except jinja2.UndefinedError as exc:
        raise RenderError(f"template {template} needs a value that was not given: "
                          f"{exc.message}.") from None
    except jinja2.TemplateNotFound as exc:
        raise RenderError(f"template {exc.name} is not in {templates_dir()}.") from None
    lines = [ln.rstrip() for ln in text.splitlines()]
    out: list[str] = []
    for ln in lines:  # at most one blank line in a row: empty blocks leave no gaps
        if ln or (out and out[-1]):
            out.append(ln)
    return "\n".join(out).strip("\n") + "\n"


def render_string(text: str, context: dict[str, Any]) -> str:
    """Render a deck given as text with the shipped templates' environment (so it can import
    ``macros.lmp.j2``, as the scene templates do); a missing value raises :class:`RenderError`.

    >>> text = '{% from "macros.lmp.j2" import granular %}{{ granular(1e8, 0.5, 0.3, 0.5) }}'
    >>> render_string(text, {}).split()[:3]
    ['hertz/material', '100000000.0', '0.5']
    """
    env = _environment(str(templates_dir()))
    try:
        return env.from_string(text).render(**context)
    except jinja2.UndefinedError as exc:
        raise RenderError(f"a deck needs a value that was not given: {exc.message}.") from None
