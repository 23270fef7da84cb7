"""Build and locate lmpdem's LAMMPS plugin (bond style ``burgers``, pair style
``burgers/contact``, compute style ``wall/radial``).

The plugin's C++ sources ship inside the package (``lmpdem.plugin_sources``, the repository's
``plugin/burgers/``). :func:`build` compiles them with ``g++`` against the headers the ``lammps``
wheel ships (``site-packages/lammps/include/lammps``) and ``mpi.h`` from the ``mpich`` wheel
into a user cache folder, one per LAMMPS version and source hash:
``$XDG_CACHE_HOME/lmpdem/plugin/lammps-<version>-<hash>/lmpdemplugin.so`` (``~/.cache`` when
``XDG_CACHE_HOME`` is unset; ``LMPDEM_PLUGIN_DIR`` names another folder). So an install from a
wheel works from any folder, several environments share nothing by accident, and a changed
source or a new LAMMPS never loads a stale build. :func:`ensure_built` builds it on first use
(the engine calls it before every run, with a message saying so); ``lmpdem plugin build`` does
it by hand (``make install`` calls it).

LAMMPS autoloads every ``*plugin.so`` on ``LAMMPS_PLUGIN_PATH``; the wheel's ``lmp`` launcher and
``import lammps`` add :func:`plugin_dir` to that path through the ``lammps.plugins`` entry point,
and :mod:`lmpdem.engine` sets it for every run. ``import lammps`` calls every ``lammps.plugins``
entry point at import time, so :func:`plugin_dir` must stay cheap and must never raise. This
module never imports ``lammps``.

Command line::

    lmpdem plugin build [--force]      # or: python -m lmpdem.plugin build
    lmpdem plugin path

Example:
    >>> from lmpdem.plugin import plugin_path, is_built
    >>> plugin_path().name
    'lmpdemplugin.so'
"""

from __future__ import annotations

import hashlib
import importlib.metadata as metadata
import importlib.util
import logging
import math
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from .errors import ConfigError, PluginError
from .resources import package_dir

log = logging.getLogger(__name__)

PLUGIN_NAME = "lmpdemplugin.so"
STAMP_NAME = "sources.sha256"

#: compiler flags checked against the lammps 2025.7.22 wheel (see docs/engine.md, "Plugins");
#: -ffp-contract=off: no fused multiply-adds where the baseline target has them (aarch64,
#: ppc64le; x86-64's has none, its code is unchanged), so the bond kernel's lanes and its
#: one-bond path round alike (docs/bond_burgers.md)
CXXFLAGS = ("-std=c++17", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-DLAMMPS_SMALLBIG")

#: order of the ``bond_coeff`` values after the bond type (units in :data:`COEFF_UNITS`)
COEFF_NAMES = ("Kmn", "Cmn", "Kkn", "Ckn", "Kms", "Cms", "Kks", "Cks",
               "pb_kn", "pb_ks", "sigma_c", "tau_c", "lambda")
COEFF_UNITS = ("N/m", "N s/m", "N/m", "N s/m", "N/m", "N s/m", "N/m", "N s/m",
               "Pa/m", "Pa/m", "Pa", "Pa", "1")
#: order of the bond's extra ``compute bond/local`` values b1..b16
BOND_LOCAL_EXTRAS = (
    "Fn", "Fs", "Fn_burgers", "Fn_pb", "Fs_burgers", "Fs_pb", "Fsx", "Fsy", "Fsz",
    "ukn", "uks", "Mb", "Mt", "sigma", "tau", "broken")


def source_dir() -> Path:
    """The folder of the plugin's C++ sources inside the installed package."""
    return package_dir("plugin_sources")


def sources() -> list[Path]:
    """The C++ sources and headers the plugin is built from (empty if the install has none)."""
    try:
        folder = source_dir()
    except ConfigError:
        return []
    return sorted(p for p in folder.iterdir() if p.suffix in (".cpp", ".h"))


def source_hash() -> str:
    """SHA-256 over the sources' names and contents (what a build is keyed by)."""
    h = hashlib.sha256()
    for p in sources():
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def _lammps_version() -> str:
    try:
        return metadata.version("lammps")
    except metadata.PackageNotFoundError:
        return "none"


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/lmpdem/plugin`` (``~/.cache/lmpdem/plugin`` by default)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "lmpdem" / "plugin"


def build_dir() -> Path:
    """Where the plugin of this LAMMPS and these sources is built: ``LMPDEM_PLUGIN_DIR`` if set,
    else a folder of :func:`cache_root` named by the LAMMPS version and the source hash."""
    if os.environ.get("LMPDEM_PLUGIN_DIR"):
        return Path(os.environ["LMPDEM_PLUGIN_DIR"])
    return cache_root() / f"lammps-{_lammps_version()}-{source_hash()[:12]}"


def plugin_dir() -> str:
    """Folder that holds the built plugin; the wheel's launcher adds it to LAMMPS_PLUGIN_PATH.

    Never raises (it runs inside ``import lammps``).
    """
    try:
        return str(build_dir())
    except Exception:  # noqa: BLE001 - an entry point must not break `import lammps`
        try:
            return str(cache_root())
        except Exception:  # noqa: BLE001 - no HOME and no passwd entry
            return tempfile.gettempdir()


def plugin_path() -> Path:
    """Path of the built shared object (it may not exist yet: see :func:`is_built`)."""
    return build_dir() / PLUGIN_NAME


def is_built() -> bool:
    """True when the .so exists and was built from the sources installed now."""
    so = plugin_path()
    stamp = so.parent / STAMP_NAME
    if not so.is_file() or not stamp.is_file():
        return False
    return stamp.read_text().strip() == source_hash()


def ensure_built() -> Path:
    """The plugin's path, building it first (with a message) when this install has none yet.

    Raises:
        PluginError: as :func:`build`.
    """
    if is_built():
        return plugin_path()
    log.warning("lmpdem: building lmpdem's plugin for this LAMMPS into %s "
                "(once per LAMMPS version, about a minute; `lmpdem plugin build` does it ahead)",
                build_dir())
    return build(force=True)


def lammps_include_dir() -> Path:
    """``site-packages/lammps/include/lammps`` of the installed ``lammps`` wheel (not imported)."""
    spec = importlib.util.find_spec("lammps")
    if spec is None or not spec.submodule_search_locations:
        raise PluginError("the lammps Python package is not installed; run `pip install lammps`.")
    for loc in spec.submodule_search_locations:
        inc = Path(loc) / "include" / "lammps"
        if (inc / "bond.h").is_file():
            return inc
    raise PluginError(
        f"the lammps package at {list(spec.submodule_search_locations)} has no "
        "include/lammps/bond.h; the plugin needs a lammps wheel that ships its headers.")


def mpi_include_dir() -> Path:
    """Folder with ``mpi.h``: the ``mpich`` wheel's ``$PREFIX/include``, else the system's."""
    candidates: list[Path] = []
    try:
        for f in metadata.files("mpich") or []:
            if str(f).endswith("include/mpi.h"):
                candidates.append(Path(f.locate()).resolve().parent)
    except metadata.PackageNotFoundError:
        pass
    candidates += [Path(sys.prefix) / "include", Path("/usr/include/mpich"),
                   Path("/usr/include/x86_64-linux-gnu/mpich")]
    for c in candidates:
        if (c / "mpi.h").is_file():
            return c
    raise PluginError("mpi.h not found (looked in the mpich wheel, "
                      f"{sys.prefix}/include and /usr/include/mpich); run `pip install mpich`.")


def compile_command(output: Path | None = None) -> list[str]:
    """The g++ command :func:`build` runs."""
    cxx = os.environ.get("CXX") or shutil.which("g++") or "g++"
    out = output or plugin_path()
    return [cxx, *CXXFLAGS, f"-I{lammps_include_dir()}", f"-I{mpi_include_dir()}",
            *map(str, [p for p in sources() if p.suffix == ".cpp"]), "-o", str(out)]


def build(force: bool = False) -> Path:
    """Compile the plugin unless it is up to date; return the .so path.

    The compiler writes a temporary file in the build folder, renamed into place together
    with the source stamp, so a killed or concurrent build never leaves a half-written .so.

    Args:
        force: rebuild even when the .so was built from the current sources.

    Raises:
        PluginError: sources missing, no compiler, or the compiler failed (its output quoted).

    >>> build().name  # doctest: +SKIP
    'lmpdemplugin.so'
    """
    so = plugin_path()
    if not sources():
        raise PluginError("this lmpdem install holds no plugin sources (lmpdem.plugin_sources); "
                          "reinstall lmpdem from a wheel, an sdist or the repository.")
    if not force and is_built():
        log.debug("plugin %s is up to date", so)
        return so
    so.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=so.parent, prefix=".lmpdemplugin.", suffix=".so")
    os.close(fd)
    tmp = Path(tmp_name)
    digest = source_hash()
    cmd = compile_command(tmp)
    if shutil.which(cmd[0]) is None:
        tmp.unlink(missing_ok=True)
        raise PluginError(f"C++ compiler {cmd[0]!r} not found; install g++ (e.g. apt-get install "
                          "g++) or set CXX, then run `lmpdem plugin build`.")
    log.info("building %s", so)
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        tmp.unlink(missing_ok=True)
        raise PluginError(f"could not run the compiler: {exc}") from exc
    if res.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise PluginError(
            f"building lmpdem's plugin failed (exit {res.returncode}).\n"
            f"command: {' '.join(cmd)}\n{res.stdout}{res.stderr}")
    from .runfolder import write_atomic

    tmp.chmod(0o755)
    os.replace(tmp, so)  # the compiler's output put in place whole
    write_atomic(so.parent / STAMP_NAME, digest + "\n")
    return so


# ---------------------------------------------------------------------------------------------
# stiffness and time step of one bond


def _coeff_dict(coeffs: Mapping[str, float] | Sequence[float]) -> dict[str, float]:
    if isinstance(coeffs, Mapping):
        missing = [k for k in COEFF_NAMES if k not in coeffs]
        if missing:
            raise PluginError(f"bond coefficients lack {', '.join(missing)}; "
                              f"give all of {', '.join(COEFF_NAMES)}.")
        return {k: float(coeffs[k]) for k in COEFF_NAMES}
    vals = list(coeffs)
    if len(vals) != len(COEFF_NAMES):
        raise PluginError(f"{len(vals)} bond coefficients given; burgers takes "
                          f"{len(COEFF_NAMES)}: {' '.join(COEFF_NAMES)}.")
    return dict(zip(COEFF_NAMES, map(float, vals), strict=True))


def burgers_stiffness_N_per_m(coeffs: Mapping[str, float] | Sequence[float],
                              r1_m: float, r2_m: float | None = None) -> float:
    """Largest instantaneous translational stiffness of one ``burgers`` bond, N/m.

    Within one step the Burger's body is never stiffer than its Maxwell spring (the
    discrete update's tangent is ``1/C <= K_m``), and the parallel bond adds ``k A``; the
    result is ``max(Kmn + pb_kn A, Kms + pb_ks A)`` with ``A = pi (lambda min(r1, r2))**2``.

    >>> c = dict(Kmn=1e4, Cmn=1e4, Kkn=3e3, Ckn=1e4, Kms=4e3, Cms=3e3, Kks=1e3, Cks=4e3,
    ...          pb_kn=0.0, pb_ks=0.0, sigma_c=0.0, tau_c=0.0, lambda_=1.0)
    >>> c["lambda"] = c.pop("lambda_")
    >>> burgers_stiffness_N_per_m(c, 1.25e-3)
    10000.0
    """
    c = _coeff_dict(coeffs)
    r2 = r1_m if r2_m is None else r2_m
    radius = c["lambda"] * min(r1_m, r2)
    area = math.pi * radius**2
    return max(c["Kmn"] + c["pb_kn"] * area, c["Kms"] + c["pb_ks"] * area)


def burgers_rotational_stiffness_N_m(coeffs: Mapping[str, float] | Sequence[float],
                                     r1_m: float, r2_m: float | None = None) -> float:
    """Largest rotational stiffness of the parallel bond, N m/rad: ``max(pb_kn I, pb_ks J)``
    plus the shear springs' lever-arm share ``(Kms + pb_ks A) l**2`` with ``l = min(r1, r2)``."""
    c = _coeff_dict(coeffs)
    r2 = r1_m if r2_m is None else r2_m
    radius = c["lambda"] * min(r1_m, r2)
    area = math.pi * radius**2
    inertia = math.pi * radius**4 / 4.0
    lever = min(r1_m, r2)
    return max(c["pb_kn"] * inertia, c["pb_ks"] * 2.0 * inertia) + \
        (c["Kms"] + c["pb_ks"] * area) * lever**2


def burgers_critical_timestep_s(coeffs: Mapping[str, float] | Sequence[float], mass_kg: float,
                                r1_m: float, r2_m: float | None = None) -> float:
    """Central-difference stability bound of a sphere of ``mass_kg`` on one ``burgers`` bond, s.

    ``min(2 sqrt(m/k), 2 sqrt(I_s/k_rot))`` with ``k`` from :func:`burgers_stiffness_N_per_m`,
    ``k_rot`` from :func:`burgers_rotational_stiffness_N_m` and the sphere's moment of inertia
    ``I_s = 0.4 m r**2``. The dashpots need no bound of their own: the Maxwell dashpot is in series
    with its spring and the Kelvin dashpot with the Maxwell spring, and the trapezoidal update of
    each Burger's body is unconditionally stable (its tangent stiffness stays below ``K_m`` for
    any step), so only the explicit integration of the masses on the springs limits the step. A
    sphere with several bonds needs the step divided by about ``sqrt(number of bonds)``; the
    project's time-step helper applies its safety share on top (``timestep.SPRING_SHARE``).

    >>> c = [1e4, 1e4, 3e3, 1e4, 4e3, 3e3, 1e3, 4e3, 0, 0, 0, 0, 1]
    >>> round(burgers_critical_timestep_s(c, 1.96e-5, 1.25e-3) * 1e5, 2)
    8.85
    """
    if mass_kg <= 0 or r1_m <= 0:
        raise PluginError(f"mass_kg = {mass_kg} and r1_m = {r1_m} must be > 0.")
    k = burgers_stiffness_N_per_m(coeffs, r1_m, r2_m)
    dt = 2.0 * math.sqrt(mass_kg / k)
    krot = burgers_rotational_stiffness_N_m(coeffs, r1_m, r2_m)
    if krot > 0:
        inertia = 0.4 * mass_kg * r1_m**2
        dt = min(dt, 2.0 * math.sqrt(inertia / krot))
    return dt


def burgers_timestep_limit(coeffs: Mapping[str, float] | Sequence[float], mass_kg: float,
                           r1_m: float, r2_m: float | None = None, *, bonds_per_sphere: int = 1):
    """A :class:`lmpdem.timestep.Limit` for the project's time-step helper.

    >>> lim = burgers_timestep_limit([1e4, 1e4, 3e3, 1e4, 4e3, 3e3, 1e3, 4e3, 0, 0, 0, 0, 1],
    ...                              1.96e-5, 1.25e-3)
    >>> lim.name
    'bond burgers'
    """
    from .timestep import SPRING_SHARE, Limit

    bound = (burgers_critical_timestep_s(coeffs, mass_kg, r1_m, r2_m)
             / math.sqrt(max(1, bonds_per_sphere)))
    return Limit("bond burgers", SPRING_SHARE * bound, bound,
                 f"min(2 sqrt(m/k), 2 sqrt(I/k_rot))/sqrt({bonds_per_sphere}) x {SPRING_SHARE}")


def burgers_lattice_limit(coeffs: Mapping[str, float] | Sequence[float], mass_kg: float,
                          radius_m: float, lattice: str, *, contact_kn: float = 0.0,
                          contact_ks: float = 0.0, damping_ratio: float = 0.0):
    """The critical step of a whole lattice of equal spheres joined by ``burgers`` bonds
    (:func:`lmpdem.timestep.lattice_limit`): normal ``Kmn + pb_kn A``, shear ``Kms + pb_ks A``
    (the Burger's body's tangent never exceeds its Maxwell spring), bending ``pb_kn I``, twisting
    ``pb_ks J``, lever arm ``radius_m``; ``contact_kn``/``contact_ks`` add a contact's tangent
    stiffness in parallel (the pair style acts between bonded spheres too).

    >>> c = [1e4, 1e4, 3e3, 1e4, 4e3, 3e3, 1e3, 4e3, 0, 0, 0, 0, 1]
    >>> lim = burgers_lattice_limit(c, 1.96e-5, 1.25e-3, "sc")
    >>> round(lim.bound_s * 1e5, 2)
    3.13
    """
    from .timestep import lattice_limit

    c = _coeff_dict(coeffs)
    radius = c["lambda"] * radius_m
    area, inertia = math.pi * radius**2, math.pi * radius**4 / 4.0
    return lattice_limit("bond burgers lattice", lattice,
                         c["Kmn"] + c["pb_kn"] * area + contact_kn,
                         c["Kms"] + c["pb_ks"] * area + contact_ks,
                         c["pb_kn"] * inertia, c["pb_ks"] * 2.0 * inertia,
                         mass_kg, 0.4 * mass_kg * radius_m**2, radius_m,
                         damping_ratio=damping_ratio)


def main(argv: list[str] | None = None) -> int:
    """``python -m lmpdem.plugin build [--force] | path``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m lmpdem.plugin",
                                     description="Build or locate lmpdem's LAMMPS plugin.")
    sub = parser.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="compile the plugin into the user cache (lmpdem plugin path)")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    sub.add_parser("path", help="print the plugin's path")
    args = parser.parse_args(argv)
    if args.cmd == "path":
        print(plugin_path())
        return 0
    try:
        so = build(force=args.force)
    except PluginError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"lmpdem plugin: {so}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
