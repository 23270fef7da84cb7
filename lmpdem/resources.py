"""Files that ship inside the package: deck and batch templates, parameter sets, plugin sources.

In the repository they live at the top level (``templates/``, ``potentials/``,
``plugin/burgers/``); ``pyproject.toml`` maps them into the package as ``lmpdem.templates``,
``lmpdem.potentials`` and ``lmpdem.plugin_sources``, so an install from a wheel or an sdist
carries them and an editable install reads the checkout's own files. Everything is found through
:mod:`importlib.resources`, never relative to this file.

Example:
    >>> (package_dir("templates") / "base.lmp.j2").is_file()
    True
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .errors import ConfigError

#: the data packages and the repository folder each one comes from
DATA_PACKAGES = {"templates": "templates", "potentials": "potentials",
                 "plugin_sources": "plugin/burgers"}


def package_dir(name: str) -> Path:
    """The folder of data package ``name`` (one of :data:`DATA_PACKAGES`) on disk.

    Raises:
        ConfigError: an unknown name, or an install that does not hold the folder.
    """
    if name not in DATA_PACKAGES:
        raise ConfigError(f"data package {name!r} is not one of: {', '.join(DATA_PACKAGES)}.")
    try:
        files = resources.files(f"lmpdem.{name}")
    except ModuleNotFoundError:
        files = None
    path = Path(str(files)) if files is not None else None
    if path is None or not path.is_dir():
        raise ConfigError(
            f"this lmpdem install has no lmpdem.{name} data (from the repository's "
            f"{DATA_PACKAGES[name]}/ folder); reinstall it from a wheel, an sdist or the "
            "repository (`pip install .`); zipped installs are not supported.")
    return path
