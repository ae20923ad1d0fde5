"""On-disk cache of the rig-independent symbolic derivations (SymPy results, CasADi functions).

The analytic design (coefficient matching in :mod:`pamgen.model.outer_loop` and
:mod:`pamgen.model.velocity_estimator`) does not depend on the rig: it is the same for every
parameter file, and SymPy takes about a second for it.  :func:`cached` stores such a result in
``pamgen.core.resources.cache_dir("derivations")`` under a key that covers everything it can
depend on: the source files of the modules that compute it, the versions of the libraries that
represent it, and the Python version.  A changed source gives a new key (a fresh derivation);
stale entries are never read.

Concurrency: an entry is written to a temporary file in the same directory and renamed into
place (atomic on POSIX), so a reader sees a whole entry or none; a process that misses an entry
another is deriving waits for it and reads it (:func:`pamgen.core.cache_lock.once`)
instead of deriving it too.  An unreadable entry (truncated by a crash,
another library version's pickle) is derived again and replaced.  ``PAMGEN_NO_DERIVATION_CACHE``
set to a non-empty value disables the cache (always derive).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar, cast

from pamgen.core.cache_lock import once
from pamgen.core.resources import cache_dir

T = TypeVar("T")

#: set (non-empty) to bypass the cache
DISABLE_ENV = "PAMGEN_NO_DERIVATION_CACHE"


@functools.cache
def _file_digest(path: str, stamp: tuple[int, int, int, int]) -> bytes:
    """SHA-256 of a file's name and bytes, memoised on its path and ``stamp``.

    ``stamp`` is (inode, size, mtime, ctime in ns): a file edited or replaced while the process
    runs gets a new stamp and so is read again.
    """
    p = Path(path)
    return hashlib.sha256(p.name.encode() + b"\0" + p.read_bytes()).digest()


def sources_digest(sources: Sequence[Path | str]) -> bytes:
    """Digest of the names and contents of ``sources`` (each file memoised per process).

    Parameters
    ----------
    sources : sequence of Path or str
        Files, in the order they enter the digest.

    Returns
    -------
    bytes
        SHA-256 over the per-file digests.
    """
    h = hashlib.sha256()
    for src in sources:
        st = os.stat(src)
        stamp = (st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
        h.update(_file_digest(os.fspath(src), stamp))
    return h.digest()


@functools.cache
def _version(pkg: str) -> str:
    """The installed version of a distribution (its module's ``__version__`` when imported).

    :mod:`importlib.metadata` costs 40 ms of import; CasADi, SymPy and NumPy carry their
    distribution's version as ``__version__``.
    """
    mod = sys.modules.get(pkg)
    version = getattr(mod, "__version__", None)
    if isinstance(version, str):
        return version
    # here, not at the top: 40 ms (it loads email and socket), only for a package without
    # __version__, and this module is on the path of every command
    from importlib import metadata

    return metadata.version(pkg)


def _key(name: str, sources: Sequence[Path], packages: Sequence[str], salt: bytes = b"") -> str:
    h = hashlib.sha256(name.encode() + b"\0")
    h.update(sources_digest(sources))
    for pkg in packages:
        h.update(f"{pkg}={_version(pkg)}\0".encode())
    h.update(sys.version.encode())
    h.update(b"\0" + salt)
    return h.hexdigest()[:24]


def cached(
    name: str,
    sources: Sequence[Path],
    build: Callable[[], T],
    packages: Sequence[str] = ("sympy",),
    dump: Callable[[T], bytes] = pickle.dumps,
    load: Callable[[bytes], T] = pickle.loads,
    salt: bytes = b"",
    sub: str = "derivations",
) -> T:
    """Return ``build()``, from the on-disk cache when an entry for the same inputs exists.

    Parameters
    ----------
    name : str
        Name of the result (part of the key and of the file name).
    sources : sequence of Path
        Files whose contents determine the result (the deriving modules).
    build : callable
        Computes the result.
    packages : sequence of str
        Distributions whose versions are part of the key.
    dump, load : callable
        Serialisation (pickle by default; e.g. CasADi's ``Function.serialize``).
    salt : bytes, optional
        Further inputs of ``build`` that are not source files (part of the key).
    sub : str, optional
        Sub-directory of the cache directory the entry is stored in.

    Returns
    -------
    object
        The result.
    """
    if os.environ.get(DISABLE_ENV):
        return build()

    folder = cache_dir(sub)
    path = folder / f"{name}-{_key(name, sources, packages, salt)}.bin"
    # a parallel run deriving the same entry: wait and read it
    return once(path, lambda: _read(path, load), lambda: _derive(path, folder, name, build, dump))


def _read(path: Path, load: Callable[[bytes], T]) -> tuple[bool, T]:
    """(True, the entry) when it exists and loads, else (False, None)."""
    try:
        return True, load(path.read_bytes())
    except FileNotFoundError:
        pass
    except Exception:  # noqa: BLE001 - any unreadable entry is derived again and replaced
        pass
    return False, cast(T, None)


def _derive(
    path: Path, folder: Path, name: str, build: Callable[[], T], dump: Callable[[T], bytes]
) -> T:
    """``build()``, written to ``path`` atomically (a read-only cache is not an error)."""
    result = build()
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{name}-", dir=folder)
    except OSError:  # a read-only or full cache is not an error: the result is still returned
        return result
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(dump(result))
        os.replace(tmp, path)
    except OSError:
        Path(tmp).unlink(missing_ok=True)
    return result


@functools.lru_cache(maxsize=1)
def model_sources() -> tuple[Path, ...]:
    """Every source file of :mod:`pamgen.model` (sorted): what a symbolic function depends on."""
    base = Path(__file__).resolve().parent
    return tuple(sorted(p for p in base.rglob("*.py") if "__pycache__" not in p.parts))


def _serialize(fn: Any) -> bytes:
    return fn.serialize().encode()


def _deserialize(data: bytes) -> Any:
    # deferred: importing it at the top would load NumPy, CasADi with this module
    import casadi as ca

    return ca.Function.deserialize(data.decode())


def cached_function(name: str, build: Callable[[], Any]) -> Any:
    """A rig-independent CasADi function, built once and then read back from the disk cache.

    The key covers every source file of :mod:`pamgen.model` and the CasADi version; the
    function is stored with ``casadi.Function.serialize``, which keeps its instruction list
    exactly (the printed C and the Python evaluation are the same as from a fresh build).

    Parameters
    ----------
    name : str
        Name of the entry.
    build : callable
        Returns the ``casadi.Function``.

    Returns
    -------
    casadi.Function
        The function.
    """
    return cached(name, model_sources(), build, ("casadi",), _serialize, _deserialize)


def disk_cached(build: Callable[..., Any]) -> Callable[..., Any]:
    """Decorator: :func:`cached_function` for a builder of hashable arguments (memoised too).

    The entry's name is the builder's name and its arguments, e.g. ``build_truth_step-10``.
    """

    @functools.cache
    @functools.wraps(build)
    def wrapper(*args: Any) -> Any:
        name = build.__name__ + "".join(f"-{a}" for a in args)
        return cached_function(name, lambda: build(*args))

    return wrapper


def module_file(module: Any) -> Path:
    """Source file of an imported module (for :func:`cached`'s ``sources``)."""
    return Path(module.__file__)
