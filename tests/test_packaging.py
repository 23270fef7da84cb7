"""lmpdem as an installed package: its data ships inside it and it runs from any folder.

The wheel test builds a wheel of this checkout, installs it (without dependencies) into a new
virtual environment that sees the test environment's dependencies through a ``.pth`` file (so
the 300 MB of wheels are not installed again; no ``.pth`` inside that folder is processed, so
the checkout's editable install stays invisible), and runs scenes from an empty folder with an
empty plugin cache: templates, parameter sets and plugin sources must all come from the wheel.
``.ci/run`` also installs the wheel with its dependencies into a wholly fresh environment.
"""

from __future__ import annotations

import json
import os
import site
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from lmpdem import plugin, resources

ROOT = Path(__file__).resolve().parent.parent


def test_pyproject_lists_every_package_of_lmpdem():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    listed = set(pyproject["tool"]["setuptools"]["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts)
               for p in (ROOT / "lmpdem").rglob("__init__.py")}
    assert on_disk - listed == set(), "add these packages to [tool.setuptools] packages"
    data = {f"lmpdem.{name}" for name in resources.DATA_PACKAGES}
    assert data <= listed


def test_data_is_found_through_the_package():
    assert (resources.package_dir("templates") / "uniaxial.lmp.j2").is_file()
    assert (resources.package_dir("potentials") / "mortar_20C.toml").is_file()
    assert {p.name for p in plugin.sources()} >= {"bond_burgers.cpp", "lmpdem_plugin.cpp"}
    with pytest.raises(Exception, match="not one of"):
        resources.package_dir("nothing")


def test_plugin_build_is_keyed_by_sources_and_lammps(tmp_path, monkeypatch):
    monkeypatch.delenv("LMPDEM_PLUGIN_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    folder = plugin.build_dir()
    assert folder.parent == tmp_path / "lmpdem" / "plugin"
    assert plugin.source_hash()[:12] in folder.name and "lammps-" in folder.name
    assert not plugin.is_built()
    so = plugin.ensure_built()
    assert so.is_file() and plugin.is_built()
    (so.parent / plugin.STAMP_NAME).write_text("0" * 64 + "\n")  # sources changed since
    assert not plugin.is_built()


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                            "--no-build-isolation", "-q", "-w", str(tmp / "dist"), str(ROOT)],
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr
    (whl,) = (tmp / "dist").glob("lmpdem-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    inst = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index",
                           str(whl)], capture_output=True, text=True, timeout=300)
    assert inst.returncode == 0, inst.stderr
    purelib = subprocess.run([str(py), "-c",
                              "import sysconfig; print(sysconfig.get_path('purelib'))"],
                             capture_output=True, text=True, check=True).stdout.strip()
    (Path(purelib) / "_test_deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    return venv, tmp


def _env(tmp: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("LMPDEM_", "PYTHON"))}
    env["XDG_CACHE_HOME"] = str(tmp / "cache")  # an empty cache: the plugin builds on first use
    return env


@pytest.mark.engine
def test_wheel_installs_and_runs_from_an_empty_folder(wheel_env):
    venv, tmp = wheel_env
    work = tmp / "user"
    work.mkdir()
    env = _env(tmp)
    where = subprocess.run([str(venv / "bin" / "python"), "-c",
                            "import lmpdem, lmpdem.resources as r; print(lmpdem.__file__); "
                            "print(r.package_dir('templates'))"],
                           cwd=work, env=env, capture_output=True, text=True, check=True)
    module, templates = where.stdout.split()
    assert str(venv) in module and str(venv) in templates and str(ROOT) not in where.stdout
    lmpdem_cli = str(venv / "bin" / "lmpdem")
    deck = subprocess.run([lmpdem_cli, "deck", "pour", "--out", "p"], cwd=work, env=env,
                          capture_output=True, text=True, timeout=120)
    assert deck.returncode == 0, deck.stderr
    run = subprocess.run([lmpdem_cli, "run", "uniaxial", "--out", "u", "--set", "diameter_m=0.01",
                          "--set", "height_m=0.01", "--set", "fill_diameter_m=0.002",
                          "--set", "strain_max=0.002"],
                         cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "building lmpdem's plugin" in run.stderr
    result = json.loads((work / "u" / "result.json").read_text())
    assert result["values"]["peak_stress_Pa"] > 0
    assert (tmp / "cache" / "lmpdem" / "plugin").is_dir()
    path = subprocess.run([lmpdem_cli, "plugin", "path"], cwd=work, env=env, capture_output=True,
                          text=True, check=True).stdout.strip()
    assert Path(path).is_file() and str(tmp / "cache") in path
