"""``generate()``: validate a parameter file, render every C source and replace the output.

The output directory is replaced as one transaction (:mod:`pamgen.codegen.outdir`): on any error
(an invalid parameter file included) nothing in it changes, a file pamgen did not write is never
deleted, and the switch to the new output is one atomic rename.  MANIFEST.json records what the
files were made from: the parameter file's digest, the digests of the generation sources
(:func:`source_digest`), the versions of the packages that shape the output, the C API version.
"""

from __future__ import annotations

import functools
import hashlib
import json
import sys
from pathlib import Path

from pamgen.codegen import emit
from pamgen.codegen.api_version import api_version_string
from pamgen.codegen.outdir import check_replaceable, discard_staging, os_error, publish, staging_dir
from pamgen.core.errors import InputError
from pamgen.core.progress import StepFn, noop
from pamgen.core.resources import logical_name, package_dir
from pamgen.model.margin_gate import Policy, check_margins
from pamgen.model.param_io import parse_params, read_limited
from pamgen.model.parameters import RigParams

#: packages whose versions can change the generated output
VERSIONED_PACKAGES = ("pamgen", "casadi", "sympy", "numpy", "jinja2")
#: progress steps of :func:`generate`
GENERATE_STEPS = 7
#: the layers whose sources make the generated files: every file of ``model/`` and ``codegen/``
GENERATION_LAYERS = ("model", "codegen")
#: the ``generator`` of MANIFEST.json that marks a directory ``generate`` may replace
GENERATOR = "pamgen generate"


def check_output_dir(out: Path, force: bool = False) -> None:
    """Refuse an --out that is not pamgen's to replace.

    An absent or empty directory, or one holding exactly the files of a previous
    ``pamgen generate`` (as listed, with their SHA-256, in its MANIFEST.json), may be replaced;
    anything else (a file pamgen did not write, a generated file edited since, a read-only
    directory) would lose the user's work.  :func:`generate` checks once before it renders and
    again, under a lock, when it switches (:mod:`pamgen.codegen.outdir`).

    Parameters
    ----------
    out : Path
        The output directory.
    force : bool
        Accept edited generated files (``--force``).

    Raises
    ------
    OutputError
        Naming --out and the rule (an :class:`~pamgen.core.errors.InputError`: exit code 2).
    """
    check_replaceable(out, (GENERATOR,), "pamgen generate", force)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@functools.lru_cache(maxsize=4)
def source_digest(folder: str) -> str:
    """SHA-256 over the sources of one generation layer (sorted names and contents).

    The layer is the package ``pamgen.<folder>``, in folder ``<folder>/`` by the layout's one
    rule; every file of it counts (``.py``, templates, runtime C), below ``__pycache__`` none.
    Files are named by their place in the repository layout (``model/plant.py``,
    ``codegen/emit.py``), so the digest is the same from the repository and from an installed
    wheel.  Computed once per process (the installed sources do not change while it runs).

    Parameters
    ----------
    folder : str
        One of :data:`GENERATION_LAYERS`.

    Returns
    -------
    str
        Hex digest.
    """
    if folder not in GENERATION_LAYERS:
        raise ValueError(f"{folder!r} is not a generation layer {GENERATION_LAYERS}")
    base = package_dir(f"pamgen.{folder}")
    files = [f for f in base.rglob("*") if f.is_file() and "__pycache__" not in f.parts]
    h = hashlib.sha256()
    for f in sorted(files, key=lambda f: f.relative_to(base).as_posix()):
        if f.suffix == ".pyc":
            continue
        rel = f"{folder}/{f.relative_to(base).as_posix()}"
        h.update(rel.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _render(params: RigParams, raw: bytes, name: str, prefix: str, step: StepFn) -> dict[str, str]:
    """Every generated file of a validated parameter set, MANIFEST.json included."""
    from importlib import metadata  # here: 40 ms of import that simulate does not need

    files = emit.render_sources(params, name, prefix, step)
    manifest = {
        "generator": GENERATOR,
        "params_file": name,
        "params_sha256": _sha256(raw),
        **{f"{layer}_source_sha256": source_digest(layer) for layer in GENERATION_LAYERS},
        "versions": {pkg: metadata.version(pkg) for pkg in VERSIONED_PACKAGES},
        "api_version": api_version_string(),
        "precision": f"compile-time: double by default, float with -D{prefix.upper()}_USE_FLOAT",
        "prefix": prefix,
        "sample_period_s": params.controller.sample_period_s,
        "files": {n: _sha256(text.encode()) for n, text in sorted(files.items())},
    }
    files["MANIFEST.json"] = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    return files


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
        Progress callback, called ``GENERATE_STEPS - 2`` times (no margin check, no write).
    params_name : str, optional
        Name of the parameter file in banners and the manifest; by default its
        :func:`~pamgen.core.resources.logical_name` (``pamgen verify`` passes the manifest's, so a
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
    raw = read_limited(params_path)  # the digest is of the bytes validated
    params = parse_params(raw, str(params_path))
    return _render(params, raw, params_name or logical_name(params_path), prefix, step)


def generate(
    params_path: str | Path,
    out_dir: str | Path,
    prefix: str = "pam",
    step: StepFn = noop,
    force: bool = False,
    params_name: str | None = None,
    margins: Policy = "error",
) -> dict[str, str]:
    """Validate, check the margins, render and atomically replace ``out_dir``.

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
    params_name : str, optional
        Name of the parameter file in banners and the manifest; by default its
        :func:`~pamgen.core.resources.logical_name`.  ``pamgen reidentify`` passes the name the
        file will have once its staging directory is published.
    margins : {"error", "warn"}
        What a design whose linearised loop breaks the margin bounds does
        (:func:`pamgen.model.margin_gate.check_margins`): ``error`` refuses it (nothing is
        written), ``warn`` warns and generates (``--warn-margins``).

    Returns
    -------
    dict
        Path (relative to ``out_dir``) to SHA-256 of every written file but the manifest.

    Raises
    ------
    ParameterError
        If the parameter file is invalid (nothing is written).
    MarginError
        If the design breaks a margin bound and ``margins`` is ``error`` (nothing is written).
    OutputError
        If ``out_dir`` holds files pamgen did not write or edited files, is read-only, or an
        operating-system error prevents writing (nothing is replaced).
    """
    params_path, out = Path(params_path), _out_path(out_dir)
    step("read the parameter file")
    raw = read_limited(params_path)  # read once: the digest is of the bytes validated
    params = parse_params(raw, str(params_path))
    step("check the loop's margins")
    check_margins(params, str(params_path), margins)
    check_output_dir(out, force)
    files = _render(params, raw, params_name or logical_name(params_path), prefix, step)
    manifest_text = files.pop("MANIFEST.json")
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
    return json.loads(manifest_text)["files"]


def _out_path(out_dir: str | Path) -> Path:
    """Absolute --out (symbolic links resolved), refusing names the OS cannot hold."""
    try:
        out = Path(out_dir).resolve()
    except (OSError, RuntimeError) as exc:
        raise InputError(f"--out {out_dir}: cannot be resolved: {exc}") from exc
    if not out.name or out == out.parent:
        raise InputError(f"--out {out_dir}: must name a directory below an existing one")
    return out
