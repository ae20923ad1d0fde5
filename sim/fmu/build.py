"""Assemble, compile and zip an FMU: ``pamgen fmu [--plant]``.

An FMU is a zip file (FMI 2.0, co-simulation):

* ``modelDescription.xml``: the variables (:mod:`pamgen.sim.fmu.variables`), units, the sources;
* ``binaries/linux64/<id>.so``: the generated C and the wrapper, compiled with the project's
  strict warning set (:data:`pamgen.codegen.cflags.STRICT_FLAGS`), double precision, only the
  ``fmi2*`` functions exported;
* ``sources/``: everything needed to build it on another platform (the generated C, the
  wrapper, ``pamfmu_layout.h`` and the FMI 2.0 headers as shipped by fmpy), listed in
  ``<SourceFiles>``: compile every listed ``.c`` with ``sources/`` on the include path.

The zip is written to a temporary file next to ``--out`` and renamed over it: it is replaced
whole or not at all.
"""

from __future__ import annotations

import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from pamgen.codegen.api_version import api_version_string
from pamgen.core.errors import InputError
from pamgen.core.extras import require
from pamgen.core.files import atomic_path
from pamgen.core.progress import StepFn, noop
from pamgen.core.resources import folder, logical_name
from pamgen.model.parameters import RigParams
from pamgen.sim.fmu.plant_variables import plant_variables
from pamgen.sim.fmu.variables import controller_variables

Kind = Literal["controller", "plant"]
#: FMI model identifiers (the binary's file name)
MODEL_IDENTIFIERS: dict[str, str] = {"controller": "pamgen_controller", "plant": "pamgen_plant"}
#: generated sources each FMU compiles
GENERATED_SOURCES: dict[str, tuple[str, ...]] = {
    "controller": (
        "pam_controller.c",
        "pam_gains.c",
        "pam_params.c",
        "pam_traj.c",
        "pam_startup.c",
    ),
    "plant": ("pam_plant.c", "pam_params.c"),
}
#: hand-written wrapper sources of each FMU (package data of pamgen.sim.fmu.csrc)
WRAPPER_SOURCES: dict[str, tuple[str, ...]] = {
    "controller": ("pamfmu_fmi2.c", "pamfmu_controller.c"),
    "plant": ("pamfmu_fmi2.c", "pamfmu_plant.c"),
}
#: platform directory of the compiled binary (FMI 2.0 naming)
PLATFORM = "linux64"
#: progress steps of :func:`build_fmu`
FMU_STEPS = 4


class FmuError(RuntimeError):
    """The FMU failed fmpy's validation (a defect of pamgen: nothing is written)."""


@dataclass(frozen=True)
class FmuResult:
    """A written FMU."""

    path: Path
    guid: str
    model_identifier: str
    n_variables: int
    size_bytes: int
    problems: list[str]


def fmi_header_dir() -> Path:
    """Directory of fmpy's FMI headers (the ``fmu`` extra)."""
    fmpy = require("fmpy", "fmu", "pamgen fmu")
    return Path(fmpy.__file__).resolve().parent / "c-code"


def _description(kind: Kind, params_name: str, params: RigParams) -> str:
    # deferred: importing them at the top would load NumPy, CasADi with this module
    from pamgen.model.symbols import specialised_names
    from pamgen.model.trajectory import PLAN_SIZE

    if kind == "plant":
        return (
            f"pamgen model-consistent truth plant of {params_name}: eq. (15) with the valve-spool "
            "lag; each fmi2DoStep integrates with the inputs held, adaptively (truth.adaptive: the "
            "Dormand-Prince 5(4) step pam_truth_dp54_step with pamgen simulate's step-size "
            "control, truth.rtol) or with RK4 steps of at most truth.max_step_s "
            "(pam_truth_rk4_step); inputs valve_V, mass_kg, p_noise_Pa, outputs the state and "
            "the encoder and pressure readings"
        )
    # what the build fixes for these parameters (pamgen.model.symbols.specialise)
    fixed = specialised_names(params)
    held = (
        f"; the build is specialised to the file's {', '.join(fixed)}: the controller refuses "
        "to start (start bit PARAMS) with another value, regenerate the FMU for it "
        "(pamgen fmu --params FILE)"
        if fixed
        else ""
    )
    return (
        f"pamgen cascaded tracking controller of {params_name} (generated C API "
        f"{api_version_string()}), sampled every controller.sample_period_s = "
        f"{params.controller.sample_period_s:g} s: each fmi2DoStep runs the samples whose "
        "instants lie in [t, t+h) with the inputs held. Fixed at generation time and not "
        f"variables: the valve's orifice law (valve.flow_law = {int(params.valve.flow_law)}) and "
        f"the planner's plan layout ({PLAN_SIZE} values){held}"
    )


def _includes(text: str) -> list[str]:
    return re.findall(r'^\s*#\s*include\s+"([^"]+)"', text, flags=re.MULTILINE)


def _stage_sources(kind: Kind, gen: Path, dest: Path) -> dict[str, bytes]:
    """Copy the FMU's C files and every header they include (transitively) into ``dest``."""
    csrc = folder("sim/fmu/csrc")
    where = {p.name: p for d in (gen, csrc, fmi_header_dir()) for p in sorted(d.glob("*.h"))}
    todo = [gen / f for f in GENERATED_SOURCES[kind]] + [csrc / f for f in WRAPPER_SOURCES[kind]]
    files: dict[str, bytes] = {}
    while todo:
        src = todo.pop()
        if src.name in files:
            continue
        data = src.read_bytes()
        files[src.name] = data
        for inc in _includes(data.decode()):
            if inc == "pamfmu_layout.h":  # rendered afterwards
                continue
            if inc not in where:
                raise FileNotFoundError(f"{src.name} includes {inc}, which pamgen cannot find")
            todo.append(where[inc])
    for name, data in files.items():
        (dest / name).write_bytes(data)
    return files


def _zip(root: Path, out: Path) -> None:
    """Zip ``root`` into ``out`` atomically, with fixed timestamps (reproducible)."""
    with atomic_path(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(p for p in root.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(f.relative_to(root).as_posix(), (1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, f.read_bytes())


def build_fmu(
    params_path: str | Path,
    out: str | Path,
    kind: Kind = "controller",
    step: StepFn = noop,
) -> FmuResult:
    """Build the controller (or the truth-plant) FMU of a parameter file.

    Parameters
    ----------
    params_path : str or Path
        Rig parameter file (the controller's, or the simulated rig's for the plant).
    out : str or Path
        The ``.fmu`` to write (replaced whole).
    kind : {"controller", "plant"}
        Which FMU.
    step : callable, optional
        Progress callback, called :data:`FMU_STEPS` times.

    Returns
    -------
    FmuResult
        Path, GUID, size and fmpy's validation problems (always empty: see Raises).

    Raises
    ------
    ParameterError
        For an invalid parameter file (nothing is written).
    InputError
        For an --out that does not end in ``.fmu`` or is a directory.
    MissingExtraError
        Without the ``fmu`` extra (fmpy: the FMI headers and the validation).
    FmuError
        When fmpy finds a problem in the assembled FMU (nothing is written).
    """
    # deferred: importing it at the top would load NumPy with this module
    from pamgen.codegen.cbuild import compile_c

    # deferred: importing it at the top would load NumPy with this module
    from pamgen.model.param_io import load_params

    # deferred: importing it at the top would load Jinja2 with this module
    from pamgen.sim.fmu.description import render

    # deferred: importing it at the top would load NumPy, CasADi, Jinja2 with this module
    from pamgen.sim.simulate import generated_dir_for

    out = Path(out)
    if out.suffix != ".fmu" or out.is_dir():
        raise InputError(f"--out {out}: must be a file name ending in .fmu")
    validation = require("fmpy.validation", "fmu", "pamgen fmu")
    step("read the parameter file and generate the C")
    params = load_params(Path(params_path))
    gen = generated_dir_for(params)
    fv = controller_variables(params) if kind == "controller" else plant_variables(params)
    ident = MODEL_IDENTIFIERS[kind]
    with tempfile.TemporaryDirectory(prefix="pamgen-fmu-") as tmp:
        root = Path(tmp) / "fmu"
        src = root / "sources"
        src.mkdir(parents=True)
        step("assemble the sources and modelDescription.xml")
        files = _stage_sources(kind, gen, src)
        c_files = sorted(n for n in files if n.endswith(".c"))
        rendered = render(
            fv,
            ident,
            _description(kind, logical_name(Path(params_path)), params),
            c_files,
            files,
            (6.0, params.controller.sample_period_s),
        )
        (src / "pamfmu_layout.h").write_text(rendered.layout_header, encoding="utf-8")
        (root / "modelDescription.xml").write_text(rendered.model_description, encoding="utf-8")
        step("compile the binary")
        binary = root / "binaries" / PLATFORM / f"{ident}.so"
        compile_c(
            [src / f for f in c_files],
            Path(tmp) / f"{ident}.so",
            "double",
            include=[src],
            extra=["-fvisibility=hidden"],
        )
        binary.parent.mkdir(parents=True)
        shutil.copyfile(Path(tmp) / f"{ident}.so", binary)
        step("validate (fmpy) and zip")
        problems = list(validation.validate_fmu(str(root)))
        if problems:
            raise FmuError("fmpy's validation of the FMU failed:\n" + "\n".join(problems))
        _zip(root, out)
    return FmuResult(out, rendered.guid, ident, len(fv.all()), out.stat().st_size, problems)
