"""Render the generated C sources from the symbolic kernels (Jinja2 templates, StrictUndefined).

Templates hold file structure only; every expression comes from :mod:`pamgen.codegen.printer`, every
name from :class:`pamgen.codegen.kernels.Naming`, every number from the model.  No timestamps: the
output is a pure function of the parameter file, the model sources and the tool versions.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import jinja2
import numpy as np

from pamgen.codegen.api_version import API_VERSION, api_version_string
from pamgen.codegen.cflags import (
    C_STANDARD,
    GCC_CONTROLLER_CODEGEN,
    STRICT_FLAGS,
    WARNING_FLAGS,
)
from pamgen.codegen.cformat import check_columns, format_c
from pamgen.codegen.example import DEMO, reactions
from pamgen.codegen.kernels import Naming, emit_kernel
from pamgen.codegen.outputs import OUTPUT_FILES, files_of
from pamgen.codegen.printer import MATH_MACROS, c_literal
from pamgen.codegen.runtime_c import runtime_source
from pamgen.codegen.runtime_specs import (
    envelope_runtime_specs,
    gains_runtime_specs,
    runtime_specs,
)
from pamgen.codegen.specs import kernel_specs
from pamgen.codegen.specs_plant import N_SPOOL_EVENTS
from pamgen.codegen.startup_specs import startup_kernel_specs, startup_runtime_specs
from pamgen.core.progress import StepFn, noop
from pamgen.core.resources import cache_dir
from pamgen.model import signals as sg
from pamgen.model import startup_signals as ss
from pamgen.model.float_checks import float_violations
from pamgen.model.gain_checks import gain_violations
from pamgen.model.gains import GAIN_FIELDS, GAIN_STATUS_BITS
from pamgen.model.measured_flow import VALVE_FLOW
from pamgen.model.move_check import CHECK_POINTS, CHECK_STEPS, FITS, INVALID, NEVER, SLOWER
from pamgen.model.param_io import ParameterError
from pamgen.model.parameters import RigParams, flatten, runtime_fields
from pamgen.model.plant import PLANT_STATES
from pamgen.model.supervision import NOT_STARTED, TRACKING
from pamgen.model.trajectory import PLAN_FIELDS
from pamgen.model.truth.plant import TRUTH_STATES

BANNER_SOURCE = "pamgen (model/, codegen/) from {params_name}"
#: macros types.h.jinja defines as selections rather than as libm functions
SELECT_MACROS = ("SIGN", "FMIN", "FMAX")


def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("pamgen.codegen", "templates"),
        # compiled templates are kept in the cache dir, keyed on each template's source (Jinja
        # checks the checksum; written to a temporary file and renamed)
        bytecode_cache=jinja2.FileSystemBytecodeCache(str(cache_dir("jinja"))),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def _struct_fields_params() -> list[dict[str, object]]:
    seen: dict[str, dict[str, object]] = {}
    for sf in runtime_fields():
        if sf.c_name not in seen:
            seen[sf.c_name] = {"name": sf.c_name, "len": 0, "unit": sf.unit, "doc": sf.doc}
        if sf.index is not None:
            seen[sf.c_name]["len"] = int(seen[sf.c_name]["len"]) + 1  # type: ignore[call-overload]
    return list(seen.values())


def _initializer(values: list[float], lengths: list[int], prefix: str) -> list[str]:
    """One initializer entry per struct field: a literal or a brace list."""
    out, i = [], 0
    for n in lengths:
        if n == 0:
            out.append(c_literal(values[i], prefix))
            i += 1
        else:
            out.append("{" + ", ".join(c_literal(v, prefix) for v in values[i : i + n]) + "}")
            i += n
    return out


def render_sources(
    params: RigParams, params_name: str, prefix: str = "pam", step: StepFn = noop
) -> dict[str, str]:
    """Render every generated file but the manifest (:data:`pamgen.codegen.outputs.OUTPUT_FILES`).

    Parameters
    ----------
    params : RigParams
        Validated parameter set.
    params_name : str
        Name of the parameter file for the banner (a relative path, no timestamp).
    prefix : str
        Lower-case prefix of every C symbol and file name.
    step : callable, optional
        Progress callback, called :data:`RENDER_STEPS` times.

    Returns
    -------
    dict
        Output path (relative to the output directory) to contents.

    Raises
    ------
    ParameterError
        If a gain or a derived constant is not finite or not representable in
        single precision (:mod:`pamgen.model.gain_checks`), naming the parameters it comes from.
    """
    nm = Naming(prefix)
    specs, k = kernel_specs(params, nm, step)
    specs.update(startup_kernel_specs(params, nm))
    prm_vals = flatten(params)
    pfields = _struct_fields_params()
    gains = np.asarray(k.gains(prm_vals), float).ravel().tolist()
    errs = gain_violations(gains)
    if not errs:  # the step's derived constants as pam_gains_derive computes them in float
        derive = specs["derive"].fn
        names = [f"derived[{i}]" for i in range(derive.nnz_out(0))]
        errs = float_violations(derive, [prm_vals, gains], names)
    if errs:  # before printing: a non-finite constant must be the user's error, not a crash
        raise ParameterError(params_name, errs)
    step("print the C kernels")
    # the model's and the specs' texts name C symbols with the default prefix
    emitted = {
        key: emit_kernel(dataclasses.replace(spec, doc=_prefixed(spec.doc, prefix)), nm)
        for key, spec in specs.items()
    }
    # the argument docs name C symbols with the default prefix too
    emitted = {
        key: dataclasses.replace(ek, doc_lines=tuple(_prefixed(x, prefix) for x in ek.doc_lines))
        for key, ek in emitted.items()
    }
    fns = runtime_specs(nm)
    env_fns = envelope_runtime_specs(nm)
    gain_fns = gains_runtime_specs(nm)
    start_fns = startup_runtime_specs(nm)
    runtime = {
        key: SimpleNamespace(
            signature=fn.signature(nm), doc_lines=[_prefixed(x, prefix) for x in fn.doc_lines()]
        )
        for key, fn in {**fns, **env_fns, **gain_fns, **start_fns}.items()
    }
    derived_vals = np.asarray(specs["derive"].fn(prm_vals, gains), float).ravel().tolist()
    ctx = {
        "p": nm.p,
        "P": nm.P,
        "real": nm.real,
        "banner_source": BANNER_SOURCE.format(params_name=params_name),
        "math_functions": [
            (mac, mac.lower(), mac.lower() + "f") for mac in MATH_MACROS if mac not in SELECT_MACROS
        ],
        "n_params": len(prm_vals),
        "n_gains": len(gains),
        "param_fields": pfields,
        "param_init": _initializer(prm_vals, [int(f["len"]) for f in pfields], nm.P),
        "gain_fields": GAIN_FIELDS,
        "gain_init": _initializer(
            gains + derived_vals, [g.length for g in GAIN_FIELDS] + [len(derived_vals)], nm.P
        ),
        "n_derived": len(derived_vals),
        "gain_status_bits": GAIN_STATUS_BITS,
        "gain_checks": [
            (f"{g.name}[{j}]", f"{nm.P}_GAINS_BAD_{g.name.upper()}")
            for g in GAIN_FIELDS
            for j in range(g.length)
        ],
        "state": sg.CONTROLLER_STATE,
        "meas": sg.MEAS,
        "ref": sg.REF,
        "diag": sg.DIAG,
        # the model's texts name the C functions with the default prefix
        "status_bits": [(n, b, _prefixed(doc, prefix)) for n, b, doc in sg.STATUS_BITS],
        "fault_mask": sg.FAULT_MASK,
        "not_tracking_mask": sg.NOT_TRACKING_MASK,
        "supervision_mask": sg.SUPERVISION_MASK,
        "not_started_mode": c_literal(NOT_STARTED, nm.P),
        "tracking_mode": c_literal(TRACKING, nm.P),
        "start_bits": [(n, b, _prefixed(doc, prefix)) for n, b, doc in sg.START_BITS],
        "state_machine": _prefixed(sg.STATE_MACHINE_DOC, prefix).splitlines(),
        "plant_states": PLANT_STATES,
        "kernels": SimpleNamespace(**emitted),
        "runtime": SimpleNamespace(**runtime),
        "runtime_controller": runtime_source("controller_runtime.c", nm, fns),
        "runtime_envelope": runtime_source("envelope_runtime.c", nm, env_fns),
        "runtime_gains": runtime_source("gains_runtime.c", nm, gain_fns),
        "runtime_startup": runtime_source("startup_runtime.c", nm, start_fns),
        "startup": {
            **{
                name: [sig._replace(doc=_prefixed(sig.doc, prefix)) for sig in layout]
                for name, layout in (
                    ("state", ss.STATE),
                    ("output", ss.OUTPUT),
                    ("config", ss.CONFIG),
                )
            },
            "phases": [(n, k_, _prefixed(doc, prefix)) for n, k_, doc in ss.PHASES],
            "status_bits": [(n, b, _prefixed(doc, prefix)) for n, b, doc in ss.STATUS_BITS],
            "fault_mask": ss.FAULT_MASK,
        },
        "truth_states": TRUTH_STATES,
        "n_spool_events": N_SPOOL_EVENTS,
        "sample_period": c_literal(params.controller.sample_period_s, nm.P),
        "sample_period_us": round(params.controller.sample_period_s * 1e6),
        "valve_flow": VALVE_FLOW,
        "plan_fields": PLAN_FIELDS,
        "n_truth_derived": len(specs["truth_dp54_derived"].outputs[0].bindings),
        "check": {
            "points": CHECK_POINTS,
            "steps": CHECK_STEPS,
            "codes": [
                ("FITS", FITS, "the plan fits the envelope as it is"),
                ("SLOWER", SLOWER, "it fits when stretched in time by result->slowdown"),
                ("NEVER", NEVER, "no speed fits: the load cannot be held along its path"),
                ("INVALID", INVALID, f"the plan is invalid (plan[{nm.P}_PLAN_VALID] = 0)"),
            ],
            "n_seg": sum(1 for n, _, _ in PLAN_FIELDS if n.endswith("_t")),
        },
    }
    ctx.update(_build_context(prefix))
    ctx["reactions"] = [{**r, "doc": _prefixed(str(r["doc"]), prefix)} for r in reactions(prefix)]
    ctx["demo"] = {
        k: (str(v) if isinstance(v, int) else c_literal(v, nm.P)) for k, v in DEMO.items()
    }
    step("render the files")
    env = _env()
    return {
        f.path(prefix): _laid_out(
            f.path(prefix), env.get_template(f.template).render({**ctx, "template": f.template})
        )
        for f in OUTPUT_FILES
        if f.template is not None
    }


def _laid_out(path: str, text: str) -> str:
    """A generated C file wrapped at 100 columns (:mod:`pamgen.codegen.cformat`), checked."""
    if not path.endswith((".c", ".h")):
        return text
    return check_columns(path, format_c(text))


def _prefixed(text: str, prefix: str) -> str:
    """A model text that names C symbols (``pam_ctrl_init``) with the prefix of this run."""
    return text.replace("pam_", f"{prefix}_").replace("PAM_", f"{prefix.upper()}_")


def _build_context(prefix: str) -> dict[str, object]:
    """File lists, flags and the API version for the build files, the example and the banners."""
    return {
        "api_version": api_version_string(),
        "api_major": API_VERSION[0],
        "api_minor": API_VERSION[1],
        "headers": files_of("header", prefix),
        "controller_sources": files_of("library", prefix),
        "plant_sources": files_of("plant", prefix),
        "example_sources": files_of("example", prefix),
        "c_standard": C_STANDARD,
        "warning_flags": WARNING_FLAGS,
        "strict_flags": STRICT_FLAGS,
        "controller_codegen": GCC_CONTROLLER_CODEGEN,
    }
