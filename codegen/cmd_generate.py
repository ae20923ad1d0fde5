"""Generate the fixed-rate controller C sources for a rig parameter file.

Writes the C sources, the build files (CMake, Make), an example loop and MANIFEST.json into the
output directory (the files are listed below).  The directory is replaced as one transaction
(:mod:`pamgen.outdir`): on any error (an invalid parameter file included) nothing in it
changes, a file pamgen did not write is never deleted, and the switch to the new output is one
atomic rename.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import json
import sys
from pathlib import Path

from pamgen.api_version import api_version_string
from pamgen.errors import InputError
from pamgen.model.param_io import parse_params, read_limited
from pamgen.outdir import check_replaceable, discard_staging, os_error, publish, staging_dir
from pamgen.outputs import help_listing
from pamgen.progress import StepFn, noop
from pamgen.resources import logical_name, package_dir, pamgen_dir, reference_params_file

HELP = "generate the controller C code, build files and an example for a parameter file"
EPILOG = "files written into --out (prefix pam):\n" + help_listing("pam")
#: packages whose versions can change the generated output
VERSIONED_PACKAGES = ("pamgen", "casadi", "sympy", "numpy", "jinja2")
#: progress steps of :func:`generate`
GENERATE_STEPS = 6
#: source folders that the generated output does not depend on (excluded from the digests)
NOT_GENERATION_INPUTS = (
    "model/identify",
    "codegen/csim",
    "codegen/simulate.py",
    "codegen/sim_report.py",
    "codegen/scenario.py",
    "codegen/cmd_simulate.py",
    "codegen/cmd_identify.py",
    "codegen/cmd_reidentify.py",
    "codegen/progress.py",
    "codegen/reidentify.py",
    "codegen/reidentify_checks.py",
    "codegen/reidentify_scenario.py",
    "codegen/cbuild.py",
    "codegen/objcache.py",
    "codegen/sim_plots.py",
    "codegen/api_surface.py",
    "codegen/extras.py",
    "codegen/cli_options.py",
    "codegen/cmd_verify.py",
    "codegen/cmd_vectors.py",
    "codegen/cli.py",
    "codegen/cmd_fmu.py",
    "codegen/cmd_analyze.py",
    "codegen/analysis",
    "codegen/outdir.py",
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen generate``."""
    p.add_argument(
        "--params",
        default=str(reference_params_file()),
        metavar="FILE",
        help="rig parameter file (TOML; default: the bundled params/reference_rig.toml)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (replaced)")
    p.add_argument(
        "--prefix",
        default="pam",
        type=_prefix,
        help="prefix of every C symbol and file, a lower-case C identifier (default: pam)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace generated files of --out even if they were edited since (or its "
        "MANIFEST.json was merged by git); files it did not write are still never deleted",
    )


def _prefix(text: str) -> str:
    """Validate --prefix: a lower-case C identifier."""
    if not (text.isidentifier() and text.isascii() and text == text.lower()):
        raise argparse.ArgumentTypeError(
            f"must be a lower-case C identifier (letters, digits, _; not starting with a digit), "
            f"got {text!r}"
        )
    return text


#: the ``generator`` of MANIFEST.json that marks a directory ``generate`` may replace
GENERATOR = "pamgen generate"


def check_output_dir(out: Path, force: bool = False) -> None:
    """Refuse an --out that is not pamgen's to replace.

    An absent or empty directory, or one holding exactly the files of a previous
    ``pamgen generate`` (as listed, with their SHA-256, in its MANIFEST.json), may be replaced;
    anything else (a file pamgen did not write, a generated file edited since, a read-only
    directory) would lose the user's work.  :func:`generate` checks once before it renders and
    again, under a lock, when it switches (:mod:`pamgen.outdir`).

    Parameters
    ----------
    out : Path
        The output directory.
    force : bool
        Accept edited generated files (``--force``).

    Raises
    ------
    OutputError
        Naming --out and the rule (an :class:`~pamgen.errors.InputError`: exit code 2).
    """
    check_replaceable(out, (GENERATOR,), "pamgen generate", force)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _versions() -> dict[str, str]:
    """Installed versions of :data:`VERSIONED_PACKAGES` (for the manifest)."""
    from importlib import metadata  # here: 40 ms of import that simulate does not need

    return {pkg: metadata.version(pkg) for pkg in VERSIONED_PACKAGES}


@functools.lru_cache(maxsize=4)
def source_digest(folder: str) -> str:
    """SHA-256 over the generation sources of one package folder (sorted names and contents).

    Files are named by their place in the repository layout (``model/plant.py``,
    ``codegen/emit.py``), so the digest is the same from the repository and from an installed
    wheel.  Folders in :data:`NOT_GENERATION_INPUTS` (identification, simulation harness) are
    excluded: they do not change the generated files.

    Parameters
    ----------
    folder : str
        ``model`` or ``codegen``.

    Computed once per process (the installed sources do not change while it runs).

    Returns
    -------
    str
        Hex digest.
    """
    if folder == "model":
        base, members = package_dir("pamgen.model"), "**/*"
    elif folder == "codegen":
        base, members = pamgen_dir(), "*"
    else:
        raise ValueError(f"unknown source folder {folder!r}")
    files = list(base.glob(members))
    if folder == "codegen":  # the package itself: its modules and templates, no subpackages
        files += list((base / "templates").glob("*"))
    h = hashlib.sha256()
    for f in sorted(files, key=lambda f: f.relative_to(base).as_posix()):
        rel = f"{folder}/{f.relative_to(base).as_posix()}"
        if rel.startswith(NOT_GENERATION_INPUTS) or "__pycache__" in f.parts:
            continue
        if f.is_file() and f.suffix in (".py", ".jinja"):
            h.update(rel.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def render_all(
    params_path: str | Path,
    prefix: str = "pam",
    step: StepFn = noop,
    params_name: str | None = None,
) -> dict[str, str]:
    """Render every generated file, MANIFEST.json included, in memory.

    Parameters
    ----------
    params_path : str or Path
        Rig parameter file.
    prefix : str
        C symbol prefix.
    step : callable, optional
        Progress callback, called ``GENERATE_STEPS - 1`` times.
    params_name : str, optional
        Name of the parameter file in banners and the manifest; by default its
        :func:`~pamgen.resources.logical_name` (``pamgen verify`` passes the manifest's, so a
        check from another working directory compares like with like).

    Returns
    -------
    dict
        Relative path to text of every file.

    Raises
    ------
    ParameterError
        If the parameter file is invalid.
    """
    params_path = Path(params_path)
    step("read the parameter file")
    raw = read_limited(params_path)  # as generate(): the digest is of the bytes validated
    params = parse_params(raw, str(params_path))
    from pamgen.emit import render_sources  # heavy (CasADi, SymPy): only for a valid file

    name = params_name or logical_name(params_path)
    files = render_sources(params, name, prefix, step)
    digests = {n: _sha256(text.encode()) for n, text in sorted(files.items())}
    manifest = {
        "generator": "pamgen generate",
        "params_file": name,
        "params_sha256": _sha256(raw),
        "model_source_sha256": source_digest("model"),
        "codegen_source_sha256": source_digest("codegen"),
        "versions": _versions(),
        "api_version": api_version_string(),
        "precision": f"compile-time: double by default, float with -D{prefix.upper()}_USE_FLOAT",
        "prefix": prefix,
        "sample_period_s": params.controller.sample_period_s,
        "files": digests,
    }
    files["MANIFEST.json"] = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    return files


def generate(
    params_path: str | Path,
    out_dir: str | Path,
    prefix: str = "pam",
    step: StepFn = noop,
    force: bool = False,
) -> dict[str, str]:
    """Validate, render and atomically replace ``out_dir`` with the generated sources.

    Parameters
    ----------
    params_path : str or Path
        Rig parameter file.
    out_dir : str or Path
        Output directory; created or replaced as a whole.
    prefix : str
        C symbol prefix.
    step : callable, optional
        Progress callback, called :data:`GENERATE_STEPS` times.
    force : bool
        Replace generated files even if edited since (``--force``); files not listed in the
        output's MANIFEST.json are never deleted.

    Returns
    -------
    dict
        Path (relative to ``out_dir``) to SHA-256 of every written file but the manifest.

    Raises
    ------
    ParameterError
        If the parameter file is invalid (nothing is written).
    OutputError
        If ``out_dir`` holds files pamgen did not write or edited files, is read-only, or an
        operating-system error prevents writing (nothing is replaced).
    """
    params_path, out = Path(params_path), _out_path(out_dir)
    step("read the parameter file")
    raw = read_limited(params_path)  # read once: the digest is of the bytes validated
    params = parse_params(raw, str(params_path))
    check_output_dir(out, force)
    from pamgen.emit import render_sources  # heavy (CasADi, SymPy): only for a valid file

    files = render_sources(params, logical_name(params_path), prefix, step)
    digests = {name: _sha256(text.encode()) for name, text in sorted(files.items())}
    manifest = {
        "generator": "pamgen generate",
        "params_file": logical_name(params_path),
        "params_sha256": _sha256(raw),
        "model_source_sha256": source_digest("model"),
        "codegen_source_sha256": source_digest("codegen"),
        "versions": _versions(),
        "api_version": api_version_string(),
        "precision": f"compile-time: double by default, float with -D{prefix.upper()}_USE_FLOAT",
        "prefix": prefix,
        "sample_period_s": params.controller.sample_period_s,
        "files": digests,
    }
    manifest_text = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    tmp = staging_dir(out, GENERATOR)
    step("write the files")
    try:
        try:  # the manifest first: after a crash it tells the next run what is pamgen's
            (tmp / "MANIFEST.json").write_text(manifest_text, encoding="utf-8", newline="\n")
            for name, text in files.items():
                dest = tmp / name
                dest.parent.mkdir(parents=True, exist_ok=True)
                dest.write_text(text, encoding="utf-8", newline="\n")
        except OSError as exc:
            raise os_error(out, exc, "write the new output next to it") from exc
        for note in publish(tmp, out, (GENERATOR,), "pamgen generate", force):
            print(f"note: {note}", file=sys.stderr)
    finally:
        discard_staging(tmp)
    return digests


def replace_dir(new: Path, out: Path, generators: tuple[str, ...] = (GENERATOR,)) -> list[str]:
    """Replace directory ``out`` by the complete staging directory ``new`` (atomic switch).

    Kept for the callers of the former two-rename version; see :func:`pamgen.outdir.publish`.

    Parameters
    ----------
    new : Path
        Staging directory from :func:`pamgen.outdir.staging_dir`, with its MANIFEST.json.
    out : Path
        Directory to replace (created if absent).
    generators : tuple of str
        Generators whose outputs may be replaced.

    Returns
    -------
    list of str
        Notes about recovered leftovers of interrupted runs.
    """
    return publish(new, out, generators, " or ".join(generators))


def _out_path(out_dir: str | Path) -> Path:
    """Absolute --out (symbolic links resolved), refusing names the OS cannot hold."""
    try:
        out = Path(out_dir).resolve()
    except (OSError, RuntimeError) as exc:
        raise InputError(f"--out {out_dir}: cannot be resolved: {exc}") from exc
    if not out.name or out == out.parent:
        raise InputError(f"--out {out_dir}: must name a directory below an existing one")
    return out


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen generate``."""
    from pamgen.progress import Progress

    with Progress("generate", GENERATE_STEPS, args.quiet) as bar:
        digests = generate(args.params, args.out, args.prefix, bar.step, args.force)
    print(f"wrote {len(digests) + 1} files to {args.out}")
    return 0
