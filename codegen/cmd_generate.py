"""Generate the fixed-rate controller C sources for a rig parameter file.

Writes the C sources, the build files (CMake, Make), an example loop and MANIFEST.json into the
output directory (the files are listed below).  The directory is replaced atomically: on any
error (an invalid parameter file included) nothing in it changes.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import json
import os
import shutil
import tempfile
from importlib import metadata
from pathlib import Path

from pamgen.api_version import api_version_string
from pamgen.errors import InputError
from pamgen.model.param_io import load_params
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
    "codegen/cli.py",
    "codegen/cmd_fmu.py",
    "codegen/cmd_analyze.py",
    "codegen/analysis",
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


def _prefix(text: str) -> str:
    """Validate --prefix: a lower-case C identifier."""
    if not (text.isidentifier() and text.isascii() and text == text.lower()):
        raise argparse.ArgumentTypeError(
            f"must be a lower-case C identifier (letters, digits, _; not starting with a digit), "
            f"got {text!r}"
        )
    return text


def check_output_dir(out: Path) -> None:
    """Refuse an --out that is not pamgen's to replace.

    An absent or empty directory, or one holding exactly the files of a previous
    ``pamgen generate`` (as listed in its MANIFEST.json), may be replaced; anything else would
    lose the user's files.

    Parameters
    ----------
    out : Path
        The output directory.

    Raises
    ------
    InputError
        Naming --out and the rule.
    """
    if not out.exists():
        return
    if not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")
    entries = {p.relative_to(out).as_posix() for p in out.rglob("*") if not p.is_dir()}
    if not entries:
        return
    try:
        man = json.loads((out / "MANIFEST.json").read_text(encoding="utf-8"))
        known = set(man["files"]) | {"MANIFEST.json"}
        ours = man.get("generator") == "pamgen generate"
    except (OSError, ValueError, KeyError, TypeError):
        raise InputError(
            f"--out {out}: not empty and not written by pamgen generate (no "
            "readable MANIFEST.json); refusing to replace it"
        ) from None
    foreign = sorted(entries - known)
    if not ours or foreign:
        raise InputError(
            f"--out {out}: holds files pamgen did not write ({', '.join(foreign)}); "
            "refusing to replace it"
        )


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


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


def generate(
    params_path: str | Path, out_dir: str | Path, prefix: str = "pam", step: StepFn = noop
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

    Returns
    -------
    dict
        Path (relative to ``out_dir``) to SHA-256 of every written file but the manifest.

    Raises
    ------
    ParameterError
        If the parameter file is invalid (nothing is written).
    InputError
        If ``out_dir`` holds files pamgen did not write (nothing is written).
    """
    params_path, out = Path(params_path), Path(out_dir).resolve()
    step("read the parameter file")
    params = load_params(params_path)
    check_output_dir(out)
    from pamgen.emit import render_sources  # heavy (CasADi, SymPy): only for a valid file

    files = render_sources(params, logical_name(params_path), prefix, step)
    digests = {name: _sha256(text.encode()) for name, text in sorted(files.items())}
    manifest = {
        "generator": "pamgen generate",
        "params_file": logical_name(params_path),
        "params_sha256": _sha256(params_path.read_bytes()),
        "model_source_sha256": source_digest("model"),
        "codegen_source_sha256": source_digest("codegen"),
        "versions": {pkg: metadata.version(pkg) for pkg in VERSIONED_PACKAGES},
        "api_version": api_version_string(),
        "precision": f"compile-time: double by default, float with -D{prefix.upper()}_USE_FLOAT",
        "prefix": prefix,
        "sample_period_s": params.controller.sample_period_s,
        "files": digests,
    }
    files["MANIFEST.json"] = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp makes 0700; the output gets the user's usual mode
    step("write the files")
    try:
        for name, text in files.items():
            dest = tmp / name
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_text(text, encoding="utf-8", newline="\n")
        replace_dir(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    return digests


def replace_dir(new: Path, out: Path) -> None:
    """Replace directory ``out`` by ``new`` with two renames, restoring ``out`` on failure.

    Parameters
    ----------
    new : Path
        Complete new directory (on the same file system).
    out : Path
        Directory to replace (created if absent).
    """
    if not out.exists():
        os.replace(new, out)
        return
    old = out.with_name(f".{out.name}.old-{os.getpid()}")
    os.replace(out, old)
    try:
        os.replace(new, out)
    except OSError:
        os.replace(old, out)
        raise
    shutil.rmtree(old)


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen generate``."""
    from pamgen.progress import Progress

    with Progress("generate", GENERATE_STEPS, args.quiet) as bar:
        digests = generate(args.params, args.out, args.prefix, bar.step)
    print(f"wrote {len(digests) + 1} files to {args.out}")
    return 0
