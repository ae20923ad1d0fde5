"""Staleness: is a generated directory what this pamgen makes from its parameter file.

Regenerates in memory (:func:`pamgen.codegen.generate.render_all`, with the parameter file named as
the manifest names it, so the working directory does not matter) and compares every file byte
for byte.  The manifest is compared field by field: the parameter file's hash, the pamgen
version, the C API version, the prefix and the file digests must match; the versions of the
libraries and the source digests are reported when they differ, and fail the check only if a
generated file differs too.
"""

from __future__ import annotations

import difflib
import json
import shlex
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from pamgen.codegen.outdir import foreign_entries
from pamgen.core.resources import folder, params_dir
from pamgen.verify.report import CheckResult, VerifyInputError

#: manifest fields that must match the regeneration
MUST_MATCH = ("generator", "params_sha256", "api_version", "prefix", "files")
#: manifest fields reported when different (they only matter if a file differs)
ENVIRONMENT = ("versions", "model_source_sha256", "codegen_source_sha256")


@dataclass(frozen=True)
class GeneratedDir:
    """A directory written by ``pamgen generate`` and its manifest."""

    path: Path
    manifest: dict

    @property
    def prefix(self) -> str:
        """C symbol prefix."""
        return str(self.manifest.get("prefix", "pam"))


def read_generated(path: Path) -> GeneratedDir:
    """Read ``DIR/MANIFEST.json``.

    Raises
    ------
    VerifyInputError
        If ``path`` is not a directory written by ``pamgen generate``.
    """
    path = Path(path)
    if not path.is_dir():
        raise VerifyInputError(f"--generated {path}: not a directory")
    try:
        man = json.loads((path / "MANIFEST.json").read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise VerifyInputError(
            f"--generated {path}: no MANIFEST.json (not written by pamgen generate)"
        ) from None
    except ValueError as exc:
        raise VerifyInputError(f"--generated {path}: MANIFEST.json is not JSON ({exc})") from None
    if not isinstance(man, dict) or man.get("generator") != "pamgen generate":
        raise VerifyInputError(
            f"--generated {path}: MANIFEST.json has no generator = 'pamgen generate'"
        )
    for key in ("params_file", "prefix", "files"):
        if key not in man:
            raise VerifyInputError(f"--generated {path}: MANIFEST.json lacks {key!r}")
    return GeneratedDir(path, man)


def params_for(gen: GeneratedDir, params: str | None) -> Path:
    """The parameter file to check against: ``--params`` or the one the manifest names.

    A manifest name ``params/...`` is the bundled file of that name, anything else a path
    relative to the working directory, then to the generated directory's parent, then a file
    of that name beside the generated directory (the layout ``pamgen reidentify`` writes:
    ``params.toml`` next to ``generated/``).

    Raises
    ------
    VerifyInputError
        If the file does not exist.
    """
    if params is not None:
        p = Path(params)
        if not p.is_file():
            raise VerifyInputError(f"--params {params}: no such file")
        return p
    name = str(gen.manifest["params_file"])
    candidates = []
    if name.startswith("params/"):
        candidates.append(params_dir() / name.removeprefix("params/"))
    if name.startswith("data/"):
        candidates.append(folder("data") / name.removeprefix("data/"))
    beside = gen.path.resolve().parent
    candidates += [Path(name), beside / name, beside / Path(name).name]
    for c in candidates:
        if c.is_file():
            return c
    raise VerifyInputError(
        f"--generated {gen.path}: its MANIFEST.json names the parameter file {name!r}, which "
        "is not found here; pass it with --params"
    )


def _tree(d: Path) -> dict[str, bytes]:
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in d.rglob("*") if p.is_file()}


def regenerate_command(gen: GeneratedDir, params: Path) -> str:
    """The command that rewrites the directory.

    With ``--force`` when a generated file was edited since it was written: without it
    ``pamgen generate`` refuses to overwrite the edit.
    """
    files = gen.manifest.get("files")
    edited = isinstance(files, dict) and any(
        "(modified" in f for f in foreign_entries(gen.path, files, verify=True)
    )
    cmd = ["pamgen", "generate", "--params", str(params), "--out", str(gen.path)]
    if edited:
        cmd.append("--force")
    if gen.prefix != "pam":
        cmd += ["--prefix", gen.prefix]
    return shlex.join(cmd)


def check_staleness(gen: GeneratedDir, params: Path, max_diff_lines: int = 80) -> CheckResult:
    """Regenerate and compare (module docstring).

    Parameters
    ----------
    gen : GeneratedDir
        The directory under test.
    params : Path
        Its parameter file.
    max_diff_lines : int
        Lines of unified diff shown per differing file.

    Returns
    -------
    CheckResult
        ``staleness.regeneration``; the diff and the command that regenerates in ``details``.
    """
    # deferred: importing it at the top would load NumPy, CasADi, Jinja2 with this module
    from pamgen.codegen.generate import render_all

    fresh = {
        k: v.encode()
        for k, v in render_all(params, gen.prefix, params_name=gen.manifest["params_file"]).items()
    }
    have = _tree(gen.path)
    problems: list[str] = []
    diffs: list[str] = []
    for name in sorted(set(fresh) | set(have)):
        if name == "MANIFEST.json":
            continue
        if name not in have:
            problems.append(f"{name}: missing")
        elif name not in fresh:
            problems.append(f"{name}: not generated by pamgen (extra file)")
        elif fresh[name] != have[name]:
            problems.append(f"{name}: differs from the regeneration")
            diff = difflib.unified_diff(
                have[name].decode(errors="replace").splitlines(),
                fresh[name].decode(errors="replace").splitlines(),
                f"{gen.path.name}/{name}",
                f"regenerated/{name}",
                lineterm="",
                n=2,
            )
            diffs.append("\n".join(list(diff)[:max_diff_lines]))
    new_man = json.loads(fresh["MANIFEST.json"])
    old_man = gen.manifest
    notes: list[str] = []
    for key in MUST_MATCH:
        if old_man.get(key) != new_man.get(key):
            if key == "params_sha256":
                problems.append(
                    f"MANIFEST.json: params_sha256 {str(old_man.get(key))[:12]}... is not the "
                    f"hash of {params} ({new_man[key][:12]}...): the parameter file changed "
                    "since the code was generated"
                )
            elif key != "files" or not problems:
                problems.append(
                    f"MANIFEST.json: {key} {old_man.get(key)!r} != {new_man.get(key)!r}"
                )
    old_v, new_v = old_man.get("versions", {}), new_man["versions"]
    if old_v.get("pamgen") != new_v["pamgen"]:
        problems.append(
            f"MANIFEST.json: generated by pamgen {old_v.get('pamgen')}, this is pamgen "
            f"{metadata.version('pamgen')}"
        )
    for key in ENVIRONMENT:
        if old_man.get(key) != new_man.get(key):
            if key == "versions":
                for pkg in sorted(set(old_v) | set(new_v)):
                    if pkg != "pamgen" and old_v.get(pkg) != new_v.get(pkg):
                        notes.append(
                            f"{pkg}: generated with {old_v.get(pkg)}, here {new_v.get(pkg)}"
                        )
            else:
                notes.append(f"{key} differs (pamgen's sources changed)")
    cmd = regenerate_command(gen, params)
    props: dict[str, float | int | str] = {
        "files_compared": len(fresh) - 1,
        "files_differing": sum(1 for p in problems if "differs" in p or "missing" in p),
        "params_file": str(params),
        "pamgen_version": new_v["pamgen"],
        "api_version": str(new_man["api_version"]),
    }
    if problems:
        # the cause first: a changed parameter file or another pamgen explains the file diffs
        problems.sort(key=lambda p: not p.startswith("MANIFEST.json"))
        details = "\n".join([*problems, *diffs, f"regenerate with: {cmd}"])
        more = f" (+{len(problems) - 1} more)" if len(problems) > 1 else ""
        msg = f"{problems[0]}{more}; regenerate with: {cmd}"
        return CheckResult("staleness.regeneration", False, msg, props, details)
    msg = f"{len(fresh) - 1} files identical to the regeneration from {params}"
    if notes:
        msg += " (environment differs but the output does not: " + "; ".join(notes) + ")"
    return CheckResult("staleness.regeneration", True, msg, props, "\n".join(notes))
