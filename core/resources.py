"""Where pamgen finds its bundled data and where it may write caches.

Everything pamgen ships (parameters, scenarios, example data, templates, C sources of the
simulator and the firmware) is package data, found through :mod:`importlib.resources`, so the
same code works from the repository (editable install) and from an installed wheel.  Nothing is
ever written next to the installed package: build caches go to :func:`cache_dir`.

One rule maps the repository to import names (``pyproject.toml``,
``[tool.setuptools.package-dir]``): the package ``pamgen.X`` lives in folder ``X/``.  So a file is
named by :func:`layout_path` as it stands in the repository, whether it was found there (editable
install) or in an installed wheel, and :func:`folder` finds a folder by its name alone.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from importlib import resources
from pathlib import Path

from pamgen.core.errors import InputError

#: environment variable that overrides the cache directory
CACHE_ENV = "PAMGEN_CACHE_DIR"
#: the directory of ``--build-dir`` while a command runs (see :func:`use_cache_dir`)
_CACHE_OVERRIDE: ContextVar[Path | None] = ContextVar("pamgen_cache_override", default=None)


def package_dir(package: str) -> Path:
    """File-system directory of a pamgen (sub)package.

    Parameters
    ----------
    package : str
        Import name, e.g. ``pamgen.params``.

    Returns
    -------
    Path
        The directory (wheels and editable installs are unpacked on disk).
    """
    return Path(str(resources.files(package)))


def folder(name: str) -> Path:
    """The repository folder ``name`` (e.g. ``sim/csim``), found through its package.

    Parameters
    ----------
    name : str
        POSIX path of the folder in the repository layout.  By the layout's rule its first
        component ``X`` is the folder of the package ``pamgen.X``; the rest is a path inside it
        (which may hold only data: C sources, templates).

    Returns
    -------
    Path
        The directory, from the repository or from the installed wheel.
    """
    top, _, rest = name.strip("/").partition("/")
    base = package_dir(f"pamgen.{top}")
    return base / rest if rest else base


def params_dir() -> Path:
    """Directory of the bundled parameter files (``params/``)."""
    return folder("params")


def reference_params_file() -> Path:
    """The bundled reference rig, the default of every ``--params``."""
    return params_dir() / "reference_rig.toml"


def scenario_dir() -> Path:
    """Directory of the bundled closed-loop scenarios (``scenarios/``)."""
    return folder("scenarios")


def planner_defaults() -> tuple[float, float, float]:
    """Velocity, acceleration and jerk limits of the bundled fig5 move (the paper's)."""
    move = tomllib.loads((scenario_dir() / "fig5.toml").read_text())["move"]
    return (move["v_max_m_per_s"], move["a_max_m_per_s2"], move["j_max_m_per_s3"])


def example_data_dir(name: str = "example_rig") -> Path:
    """Directory of a bundled identification dataset (``data/NAME``)."""
    return folder("data") / name


def firmware_dir() -> Path:
    """Directory of the hand-written firmware C sources (``firmware_c/``)."""
    return folder("firmware_c")


def cache_dir(sub: str = "") -> Path:
    """Per-user cache directory for build products, created on demand.

    The ``--build-dir`` of the running command (:func:`use_cache_dir`) if given, else
    ``$PAMGEN_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/pamgen``, else ``~/.cache/pamgen``.

    Parameters
    ----------
    sub : str
        Sub-directory (e.g. ``sim``).

    Returns
    -------
    Path
        The directory (exists on return).
    """
    override, env = _CACHE_OVERRIDE.get(), os.environ.get(CACHE_ENV)
    xdg = os.environ.get("XDG_CACHE_HOME")
    if override:
        root, origin = Path(override), "--build-dir"
    elif env:
        root, origin = Path(env), f"${CACHE_ENV}"
    elif xdg:
        root, origin = Path(xdg) / "pamgen", "$XDG_CACHE_HOME"
    else:
        root, origin = Path.home() / ".cache" / "pamgen", "the home directory"
    out = root / sub if sub else root
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        why = exc.strerror or str(exc)
        raise InputError(
            f"cache directory {out} (from {origin}) cannot be created: {why}; "
            f"set {CACHE_ENV} or --build-dir to a writable directory"
        ) from exc
    return out


@contextmanager
def use_cache_dir(path: str | Path | None) -> Iterator[None]:
    """Send every :func:`cache_dir` to ``path`` inside the ``with`` block (``--build-dir``).

    Parameters
    ----------
    path : str or Path or None
        The directory (created on first use); ``None`` changes nothing.

    Yields
    ------
    None
    """
    if path is None:
        yield
        return
    token = _CACHE_OVERRIDE.set(Path(path).resolve())
    try:
        yield
    finally:
        _CACHE_OVERRIDE.reset(token)


#: the folders of bundled input files, named in banners and manifests by their layout path
DATA_FOLDERS = ("params", "scenarios", "data")


def layout_path(path: Path, folders: tuple[str, ...] = DATA_FOLDERS) -> str | None:
    """The repository-layout path of a file below one of ``folders``, else ``None``.

    Parameters
    ----------
    path : Path
        The file.
    folders : tuple of str
        Top-level folders (each a package ``pamgen.<folder>``) to look in.

    Returns
    -------
    str or None
        ``<folder>/<path inside it>`` (POSIX).
    """
    p = Path(path).resolve()
    for name in folders:
        try:
            return f"{name}/{p.relative_to(folder(name).resolve()).as_posix()}"
        except ValueError:
            continue
    return None


def logical_name(path: Path) -> str:
    """Name of a parameter or data file for banners and manifests, free of install paths.

    A bundled file is named by its place in the repository layout (``params/reference_rig.toml``);
    a file below the working directory by its relative path; any other by its base name.

    Parameters
    ----------
    path : Path
        The file.

    Returns
    -------
    str
        POSIX-style name.
    """
    bundled = layout_path(path)
    if bundled is not None:
        return bundled
    p = Path(path).resolve()
    try:
        return p.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return p.name
