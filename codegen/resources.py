"""Where pamgen finds its bundled data and where it may write caches.

Everything pamgen ships (parameters, scenarios, example data, templates, C sources of the
simulator and the firmware) is package data, found through :mod:`importlib.resources`, so the
same code works from the repository (editable install) and from an installed wheel.  Nothing is
ever written next to the installed package: build caches go to :func:`cache_dir`.

Repository layout -> import name (``pyproject.toml``, ``[tool.setuptools.package-dir]``):
``codegen/`` -> ``pamgen``, ``model/`` -> ``pamgen.model``, ``firmware_c/`` ->
``pamgen.firmware``, ``params/`` -> ``pamgen.params``, ``scenarios/`` -> ``pamgen.scenarios``,
``data/`` -> ``pamgen.example_data``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from importlib import resources
from pathlib import Path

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


def params_dir() -> Path:
    """Directory of the bundled parameter files."""
    return package_dir("pamgen.params")


def reference_params_file() -> Path:
    """The bundled reference rig, the default of every ``--params``."""
    return params_dir() / "reference_rig.toml"


def scenario_dir() -> Path:
    """Directory of the bundled closed-loop scenarios."""
    return package_dir("pamgen.scenarios")


def example_data_dir(name: str = "example_rig") -> Path:
    """Directory of a bundled identification dataset."""
    return package_dir("pamgen.example_data") / name


def firmware_dir() -> Path:
    """Directory of the hand-written firmware C sources (``firmware_c/`` in the repository)."""
    return package_dir("pamgen.firmware")


def pamgen_dir() -> Path:
    """Directory of the ``pamgen`` package itself (``codegen/`` in the repository)."""
    return package_dir("pamgen")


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
        from pamgen.errors import InputError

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
    p = Path(path).resolve()
    bundles = (
        (params_dir(), "params"),
        (scenario_dir(), "scenarios"),
        (package_dir("pamgen.example_data"), "data"),
    )
    for base, label in bundles:
        try:
            return f"{label}/{p.relative_to(base.resolve()).as_posix()}"
        except ValueError:
            continue
    try:
        return p.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return p.name
