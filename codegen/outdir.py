"""Transactional output directories: build aside, check again, switch in one atomic step.

``pamgen generate`` and ``make reidentify`` write a whole directory.  This module makes that a
transaction that never loses a file pamgen did not write:

1. :func:`staging_dir` creates a private (mode 0700) ``.NAME.new-<pid>-<random>`` next to the
   output, marked with :data:`STAGING_MARK`; the caller writes into it, MANIFEST.json first.
2. :func:`publish` takes an exclusive lock on the parent directory, recovers what a crashed run
   left behind (:func:`recover_stale`), checks the current output *again* (a file created after
   the first check is seen), gives the new directory the old one's mode, and switches with one
   ``renameat2(RENAME_EXCHANGE)``: at every instant ``NAME`` is either the complete old or the
   complete new output.  The old output, now at the staging path, is checked once more (a file
   created between the check and the switch is in it): if it holds anything foreign the switch
   is undone.  Otherwise its files are removed one by one, each only if its SHA-256 matches the
   manifest, and the directories with ``rmdir`` (which fails on anything left), so even a file
   created during the removal survives (the directory is then kept, with a warning).

**What is pamgen's.** A directory whose ``MANIFEST.json`` names one of the expected generators
and lists every file in it (``files``: relative path -> SHA-256), each with that digest. A file
that is not listed, or was edited since (digest differs), a symbolic link, a FIFO, an extra
directory: all foreign, and the output is not replaced.  An absent or empty directory may be
replaced too.

**Permissions.** The new output gets the old directory's mode, and each file the mode of the
file it replaces.  A directory or file without owner write permission (e.g. ``chmod 555``) is
taken as protected and refused, also for root (who could write it anyway).

**Fallback.** Where ``renameat2`` with ``RENAME_EXCHANGE`` is not available (not Linux, a C
library without it, or a file system that refuses it: ``ENOSYS``/``EINVAL``/``EOPNOTSUPP``),
the switch is two renames: ``NAME`` -> ``.NAME.old-<pid>``, then the new directory -> ``NAME``.
A crash between the two leaves no ``NAME``; the next run finds ``.NAME.old-*`` and renames it
back before it does anything else, so the old output is recovered, never lost.

Every operating-system error (read-only or missing parent, a name too long, no space) becomes
an :class:`OutputError` naming the path and the reason: exit code 2, never a traceback.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import hashlib
import json
import os
import re
import shlex
import stat
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from pamgen.core.errors import InputError

MANIFEST = "MANIFEST.json"
#: file that marks a staging directory that was never published (removed by :func:`publish`)
STAGING_MARK = ".pamgen-staging"
#: how long :func:`publish` waits for another pamgen writing next to the same output, s
LOCK_TIMEOUT_S = 60.0

#: staging directories this process is building right now (never "stale")
_ACTIVE: set[Path] = set()

_AT_FDCWD = -100
_RENAME_NOREPLACE = 1
_RENAME_EXCHANGE = 2
_UNSUPPORTED = {errno.ENOSYS, errno.EINVAL, getattr(errno, "EOPNOTSUPP", 95), errno.ENOTSUP}


class OutputError(InputError):
    """An output directory that cannot be written or may not be replaced (exit code 2)."""

    def with_flag(self, flag: str) -> OutputError:
        """The same error naming another option than ``--out`` (e.g. ``--report``)."""
        text = str(self)
        return OutputError(flag + text[len("--out") :] if text.startswith("--out") else text)


class OutputWarning(UserWarning):
    """Something left behind on purpose (a directory holding a file pamgen did not write)."""


def os_error(path: Path | str, exc: OSError, doing: str) -> OutputError:
    """An :class:`OutputError` for an operating-system error, naming the path and the reason."""
    where = exc.filename if exc.filename else path
    return OutputError(f"--out {path}: cannot {doing}: {exc.strerror or exc} ({where})")


def sha256_file(path: Path) -> str:
    """SHA-256 of a file's contents."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 16), b""):
            h.update(chunk)
    return h.hexdigest()


def read_manifest(d: Path, generators: Sequence[str]) -> dict[str, str] | None:
    """The ``files`` mapping of ``d/MANIFEST.json`` if one of ``generators`` wrote it, else None."""
    try:
        man = json.loads((d / MANIFEST).read_text(encoding="utf-8"))
        files = man["files"]
        if man.get("generator") not in generators or not isinstance(files, dict):
            return None
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in files.items()):
            return None
        return dict(files)
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _walk(d: Path) -> Iterator[tuple[str, os.stat_result]]:
    """(relative path, lstat) of every entry below ``d``, directories after their contents."""
    for root, dirs, files in os.walk(d, topdown=False, followlinks=False):
        base = Path(root)
        for name in [*files, *dirs]:
            p = base / name
            yield p.relative_to(d).as_posix(), os.lstat(p)


#: what a build makes from a generated ``X.c`` next to it: ``X.o`` and the compiler's side files
_OBJECT_SUFFIXES = (".o", ".obj", ".d", ".su", ".ci", ".gcno", ".gcda", ".i", ".s")
#: what an analyser writes beside a generated file ``F``: ``F.dump`` (cppcheck --dump, the
#: MISRA addon), ``F.ctu-info``, ``F.analyzerinfo``, ``F.plist``
_ANALYSIS_SUFFIXES = (".dump", ".ctu-info", ".analyzerinfo", ".plist")


def is_build_leftover(rel: str, files: dict[str, str]) -> bool:
    """Whether ``rel`` is a build product of one of the generated ``files`` (an object, a dump).

    Parameters
    ----------
    rel : str
        POSIX path relative to the output directory.
    files : dict
        The output's manifest: relative path -> SHA-256.

    Returns
    -------
    bool
        True for ``X.o`` (and the compiler's other side files) of a listed ``X.c``, and for an
        analyser's ``F.dump`` (and similar) of a listed ``F``.
    """
    p = Path(rel)
    if p.suffix in _OBJECT_SUFFIXES and p.with_suffix(".c").as_posix() in files:
        return True
    return any(rel.endswith(suf) and rel[: -len(suf)] in files for suf in _ANALYSIS_SUFFIXES)


def foreign_entries(
    d: Path, files: dict[str, str], verify: bool = True, leftovers: bool = False
) -> list[str]:
    """Entries of ``d`` that are not pamgen's according to its manifest ``files``.

    Parameters
    ----------
    d : Path
        The directory.
    files : dict
        Relative path -> SHA-256 of every file pamgen wrote (MANIFEST.json itself is implied).
    verify : bool
        Also compare the digests (False: a listed file counts as pamgen's even if edited).
    leftovers : bool
        Count build leftovers of the generated files (:func:`is_build_leftover`) as pamgen's.

    Returns
    -------
    list of str
        Foreign entries (``name (modified)`` for an edited file), sorted.
    """
    parents = {p for f in files for p in Path(f).parents if str(p) != "."}
    parents_s = {p.as_posix() for p in parents}
    out = []
    for rel, st in _walk(d):
        if stat.S_ISDIR(st.st_mode):
            if rel not in parents_s:
                out.append(rel + "/")
        elif not stat.S_ISREG(st.st_mode):
            out.append(f"{rel} (not a regular file)")
        elif rel == MANIFEST or (leftovers and is_build_leftover(rel, files)):
            continue
        elif rel not in files:
            out.append(rel)
        elif verify and sha256_file(d / rel) != files[rel]:
            out.append(f"{rel} (modified since pamgen wrote it)")
    return sorted(out)


def _protected(d: Path) -> list[str]:
    """Entries of ``d`` (itself included) without owner write permission."""
    out = []
    st = os.stat(d)
    if not st.st_mode & stat.S_IWUSR:
        out.append(f". (mode {stat.S_IMODE(st.st_mode):o})")
    for rel, st in _walk(d):
        regular = stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)
        if regular and not st.st_mode & stat.S_IWUSR:
            out.append(f"{rel} (mode {stat.S_IMODE(st.st_mode):o})")
    return out


def check_replaceable(out: Path, generators: Sequence[str], what: str, force: bool = False) -> None:
    """Refuse an output that is not pamgen's to replace.

    Parameters
    ----------
    out : Path
        The output directory.
    generators : sequence of str
        Values of ``generator`` in MANIFEST.json that mark a replaceable directory.
    what : str
        The command, for the message (``pamgen generate``).
    force : bool
        Accept listed files whose digest differs (edited generated files, or a manifest
        merged by git) and build leftovers of the generated files (objects, analyser dumps:
        :func:`is_build_leftover`), which the switch removes; other unlisted files are still
        refused.

    Raises
    ------
    OutputError
        Naming the output and the rule (not a directory, foreign or edited files, read-only).
    """
    try:
        if not os.path.lexists(out):
            return
        if out.is_symlink() or not out.is_dir():
            raise OutputError(f"--out {out}: exists and is not a directory")
        entries = os.listdir(out)
        if entries:
            files = read_manifest(out, generators)
            if files is None:
                raise OutputError(
                    f"--out {out}: not empty and not written by {what} (no readable "
                    f"{MANIFEST}); refusing to replace it"
                )
            foreign = foreign_entries(out, files, verify=not force, leftovers=force)
            built = [f for f in foreign if is_build_leftover(f, files)]
            others = [f for f in foreign if f not in built]
            if others:
                edited = any("(modified" in f for f in others)
                hint = " (--force replaces edited generated files)" if edited else ""
                raise OutputError(
                    f"--out {out}: holds files {what} did not write ({', '.join(others[:10])}"
                    f"{', ...' if len(others) > 10 else ''}); refusing to replace it{hint}"
                )
            if built:
                rm = " ".join(shlex.quote(str(out / f)) for f in built)
                raise OutputError(
                    f"--out {out}: holds build leftovers of the generated files "
                    f"({', '.join(built[:10])}{', ...' if len(built) > 10 else ''}); "
                    f"--force replaces them, or remove them with: rm -f {rm}"
                )
        prot = _protected(out)
        if prot:
            raise OutputError(
                f"--out {out}: is read-only ({', '.join(prot[:5])}); refusing to replace a "
                "protected output (chmod u+w to allow it)"
            )
    except OSError as exc:
        raise os_error(out, exc, "inspect it") from exc


def staging_dir(out: Path, generator: str) -> Path:
    """Create the private staging directory ``.NAME.new-<pid>-<random>`` next to ``out``.

    Parameters
    ----------
    out : Path
        The output directory (its parent is created if missing).
    generator : str
        Written into the staging mark.

    Returns
    -------
    Path
        The new, empty (but for the mark) directory, mode 0700.

    Raises
    ------
    OutputError
        If the parent cannot be created or written.
    """
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-{os.getpid()}-", dir=out.parent))
        _ACTIVE.add(tmp)
        mark = {"generator": generator, "pid": os.getpid()}
        (tmp / STAGING_MARK).write_text(json.dumps(mark) + "\n", encoding="utf-8")
    except OSError as exc:
        raise os_error(out, exc, "create a directory next to it") from exc
    return tmp


#: a staging directory's name (:func:`staging_dir`): ``.NAME.new-<pid>-<random>``
_STAGING_NAME = re.compile(r"\.([^/\\\s]+?)\.new-\d+-[A-Za-z0-9_]+")


def user_paths(text: str, stage: Path | None = None, out: Path | None = None) -> str:
    """``text`` with the paths of staging directories replaced by the outputs they become.

    Parameters
    ----------
    text : str
        A message.
    stage, out : Path, optional
        A staging directory and the output it replaces (exact prefix replaced first).

    Returns
    -------
    str
        Every ``.NAME.new-<pid>-<random>`` component as ``NAME``: the path the user gave, or
        the file inside it that was being written.
    """
    if stage is not None and out is not None:
        text = text.replace(str(stage), str(out))
    return _STAGING_NAME.sub(r"\1", text)


def discard_staging(tmp: Path) -> None:
    """Remove a staging directory that was not published (after an error); forget it."""
    try:
        if (tmp / STAGING_MARK).exists():
            _remove_tree_private(tmp)
    finally:
        _ACTIVE.discard(tmp)


def _remove_tree_private(d: Path) -> None:
    """Remove a private staging tree (mode 0700, marked: every file in it is pamgen's)."""
    for rel, st in _walk(d):
        p = d / rel
        try:
            if stat.S_ISDIR(st.st_mode):
                os.rmdir(p)
            else:
                os.unlink(p)
        except OSError:
            pass
    try:
        os.rmdir(d)
    except OSError:
        warnings.warn(f"kept {d}: it could not be removed", OutputWarning, stacklevel=3)


def remove_owned(
    d: Path, files: dict[str, str], verify: bool = True, leftovers: bool = False
) -> list[str]:
    """Remove pamgen's files of ``d`` and then ``d``; return what had to be kept.

    Each file is removed only if it is listed (and, with ``verify``, its digest matches);
    directories are removed with ``rmdir``, which fails on anything left, so a file that is
    not pamgen's is never deleted, also one created while this runs.  MANIFEST.json goes
    last, and only when nothing else is left: while anything remains it says what is ours.

    Parameters
    ----------
    d : Path
        The directory.
    files : dict
        Relative path -> SHA-256 (MANIFEST.json implied).
    verify : bool
        Check the digests (False for pamgen's own new output, which nobody else wrote).
    leftovers : bool
        Also remove the build leftovers of the listed files (``--force``).

    Returns
    -------
    list of str
        Entries kept (empty when ``d`` is gone).
    """
    kept = []
    for rel, st in _walk(d):
        if rel == MANIFEST:
            continue
        p = d / rel
        try:
            if stat.S_ISDIR(st.st_mode):
                os.rmdir(p)
                continue
            if stat.S_ISREG(st.st_mode) and leftovers and is_build_leftover(rel, files):
                os.unlink(p)
                continue
            if stat.S_ISREG(st.st_mode) and rel in files:
                if not verify or sha256_file(p) == files[rel]:
                    os.unlink(p)
                    continue
        except OSError:
            pass
        kept.append(rel)
    if kept:
        return sorted(kept)
    try:
        if os.path.lexists(d / MANIFEST):
            os.unlink(d / MANIFEST)
        os.rmdir(d)
    except OSError:
        return sorted(os.listdir(d)) if d.exists() else []
    return []


def _renameat2(src: Path, dst: Path, flags: int) -> bool:
    """``renameat2(src, dst, flags)``; False where the call or the flag is not supported."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    if fn(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), flags) == 0:
        return True
    err = ctypes.get_errno()
    if err in _UNSUPPORTED:
        return False
    raise OSError(err, os.strerror(err), str(src), None, str(dst))


def exchange(a: Path, b: Path) -> bool:
    """Atomically swap two directories (``RENAME_EXCHANGE``); False where unsupported."""
    return _renameat2(a, b, _RENAME_EXCHANGE)


def rename_noreplace(src: Path, dst: Path) -> None:
    """Rename ``src`` to a ``dst`` that must not exist (``RENAME_NOREPLACE`` where supported)."""
    if not _renameat2(src, dst, _RENAME_NOREPLACE):
        if os.path.lexists(dst):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(dst))
        os.rename(src, dst)


@contextmanager
def parent_lock(out: Path, timeout_s: float = LOCK_TIMEOUT_S) -> Iterator[None]:
    """Exclusive ``flock`` on the parent directory of ``out`` (one pamgen writer at a time)."""
    fd = os.open(out.parent, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | os.O_CLOEXEC)
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise OutputError(
                        f"--out {out}: another pamgen has been writing next to it for "
                        f"{timeout_s:g} s; try again later"
                    ) from None
                time.sleep(0.05)
        yield
    finally:
        os.close(fd)  # releases the lock


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _stale_pid(name: str, prefix: str) -> int | None:
    try:
        return int(name[len(prefix) :].split("-", 1)[0])
    except ValueError:
        return None


def recover_stale(out: Path, generators: Sequence[str]) -> list[str]:
    """Recover or clean what crashed runs left next to ``out`` (call with the lock held).

    * ``.NAME.old-*`` (the previous output, displaced by the two-rename fallback): renamed
      back to ``NAME`` when ``NAME`` is missing (the crash came between the renames), else its
      verified files are removed;
    * ``.NAME.new-*`` still marked as staging (never published): removed with its contents;
    * ``.NAME.new-*`` not marked (a displaced old output after an exchange, or a complete new
      one): its verified files are removed.

    Entries of a live process (its pid in the name) are left alone; anything foreign is kept,
    with an :class:`OutputWarning`.

    Parameters
    ----------
    out : Path
        The output directory.
    generators : sequence of str
        Generators whose manifests mark pamgen's files.

    Returns
    -------
    list of str
        One line per action, for the user.
    """
    notes: list[str] = []
    new_p, old_p = f".{out.name}.new-", f".{out.name}.old-"
    try:
        names = sorted(os.listdir(out.parent))
    except OSError:
        return notes
    for name in [n for n in names if n.startswith(old_p)] + [
        n for n in names if n.startswith(new_p)
    ]:
        d = out.parent / name
        prefix = old_p if name.startswith(old_p) else new_p
        pid = _stale_pid(name, prefix)
        if d in _ACTIVE or (pid is not None and pid != os.getpid() and _pid_alive(pid)):
            continue
        if d.is_symlink() or not d.is_dir():
            continue
        files = read_manifest(d, generators)
        if prefix == old_p and not os.path.lexists(out) and files is not None:
            if not foreign_entries(d, files):
                os.rename(d, out)
                notes.append(f"recovered {out} from {name} (an interrupted run)")
                continue
        if (d / STAGING_MARK).exists():
            _remove_tree_private(d)
            notes.append(f"removed {name} (an interrupted run)")
            continue
        kept = remove_owned(d, files or {}, verify=True)
        if kept:
            warnings.warn(
                f"kept {d}: it holds files pamgen did not write ({', '.join(kept[:5])})",
                OutputWarning,
                stacklevel=2,
            )
        else:
            notes.append(f"removed {name} (an interrupted run)")
    return notes


def _copy_modes(old: Path, new: Path) -> None:
    """Give ``new`` the mode of ``old`` and each file the mode of the file it replaces."""
    os.chmod(new, stat.S_IMODE(os.stat(old).st_mode))
    for rel, st in _walk(new):
        src = old / rel
        if os.path.isfile(src) and not os.path.islink(src) and stat.S_ISREG(st.st_mode):
            os.chmod(new / rel, stat.S_IMODE(os.stat(src).st_mode))


def _default_mode(new: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(new, 0o777 & ~umask)


#: test hook: called with the step name before each step of :func:`publish`
_step_hook: Callable[[str], None] = lambda step: None  # noqa: E731


def write_manifest(stage: Path, generator: str) -> dict[str, str]:
    """List every file of a complete staging directory, with its SHA-256, in MANIFEST.json.

    Parameters
    ----------
    stage : Path
        The staging directory (its staging mark is not listed).
    generator : str
        The command that wrote it (what :func:`check_replaceable` may later replace).

    Returns
    -------
    dict
        Relative path -> SHA-256 of every listed file.

    Raises
    ------
    OutputError
        If the manifest cannot be written.
    """
    files = {
        f.relative_to(stage).as_posix(): sha256_file(f)
        for f in sorted(stage.rglob("*"))
        if f.is_file() and f.name != STAGING_MARK and f.relative_to(stage).as_posix() != MANIFEST
    }
    man = {"generator": generator, "files": files}
    try:
        (stage / MANIFEST).write_text(json.dumps(man, indent=2, sort_keys=True) + "\n")
    except OSError as exc:
        raise os_error(stage, exc, "write its manifest") from exc
    return files


def publish(
    new: Path, out: Path, generators: Sequence[str], what: str, force: bool = False
) -> list[str]:
    """Replace ``out`` by the complete staging directory ``new`` in one atomic step.

    Parameters
    ----------
    new : Path
        Staging directory from :func:`staging_dir`, complete (MANIFEST.json written).
    out : Path
        Output directory (created if absent).
    generators : sequence of str
        Generators whose outputs may be replaced.
    what : str
        The command, for messages.
    force : bool
        Replace listed files even if edited (:func:`check_replaceable`).

    Returns
    -------
    list of str
        Notes (recovered or removed leftovers).

    Raises
    ------
    OutputError
        A foreign or protected output (nothing replaced), or an OS error.
    """
    new_files = read_manifest(new, generators)
    if new_files is None:
        raise ValueError(f"{new}: no {MANIFEST} of {', '.join(generators)}: not a complete output")
    try:
        with parent_lock(out):
            notes = recover_stale(out, generators)
            _step_hook("checked-stale")
            check_replaceable(out, generators, what, force)
            if os.path.lexists(out):
                _copy_modes(out, new)
            else:
                _default_mode(new)
            os.unlink(new / STAGING_MARK)
            _step_hook("unmarked")
            if not os.path.lexists(out):
                try:
                    rename_noreplace(new, out)
                    return notes
                except FileExistsError:  # created meanwhile: check it like any output
                    check_replaceable(out, generators, what, force)
            _switch(new, out, generators, new_files, what, force)
            return notes
    except OSError as exc:
        raise os_error(out, exc, "replace it") from exc
    finally:
        _ACTIVE.discard(new)


def _switch(
    new: Path,
    out: Path,
    generators: Sequence[str],
    new_files: dict[str, str],
    what: str,
    force: bool = False,
) -> None:
    """Exchange ``new`` and ``out``, verify the old output, remove it (or undo)."""
    if exchange(new, out):
        _step_hook("exchanged")
        displaced = new  # the old output now lives at the staging path
    else:  # fallback: two renames; recover_stale restores .NAME.old-* after a crash between
        displaced = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.rename(out, displaced)
        _step_hook("renamed-old")
        os.rename(new, out)
        _step_hook("renamed-new")
    files = read_manifest(displaced, generators)
    foreign = (
        foreign_entries(displaced, files, verify=not force, leftovers=force)
        if files is not None
        else ["(no manifest)"]
    )
    if foreign and os.listdir(displaced):
        _undo(new, out, displaced, new_files)
        raise OutputError(
            f"--out {out}: files appeared in it while {what} ran ({', '.join(foreign[:10])}); "
            "nothing was replaced"
        )
    kept = remove_owned(displaced, files or {}, verify=not force, leftovers=force)
    if kept:
        warnings.warn(
            f"kept {displaced}: files appeared in the old output while it was removed "
            f"({', '.join(kept[:5])})",
            OutputWarning,
            stacklevel=3,
        )


def _undo(new: Path, out: Path, displaced: Path, new_files: dict[str, str]) -> None:
    """Put the old output back and remove the new one (but anything written into it)."""
    if displaced == new:
        if not exchange(new, out):  # pragma: no cover - exchange worked a moment ago
            raise OSError(errno.EIO, "cannot undo the exchange", str(out))
    else:
        os.rename(out, new)
        os.rename(displaced, out)
    kept = remove_owned(new, new_files)
    if kept:
        warnings.warn(
            f"kept {new}: it holds files pamgen did not write ({', '.join(kept[:5])})",
            OutputWarning,
            stacklevel=3,
        )
