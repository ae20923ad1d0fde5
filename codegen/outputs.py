"""Every file ``pamgen generate`` writes: template, output name, role, one-line description.

The one list of the generated files.  :mod:`pamgen.codegen.emit` renders exactly these templates
under these names and hands the file lists of each role to the build-file templates
(``CMakeLists.txt``, ``<prefix>_sources.mk``); ``pamgen generate --help`` prints it.  This
module imports nothing heavy: the help must stay fast.
"""

from __future__ import annotations

from dataclasses import dataclass

#: roles: headers of the controller, sources of the controller library (what firmware links),
#: sources of the simulated plant (host simulation, examples), build files, example sources
ROLES = ("header", "library", "plant", "build", "example", "manifest")


@dataclass(frozen=True)
class OutputFile:
    """One generated file.

    Attributes
    ----------
    template : str or None
        Template under ``codegen/templates`` (None for MANIFEST.json, written by the emitter).
    name : str
        Output path relative to ``--out``; ``{p}`` is the prefix.
    role : str
        One of :data:`ROLES`.
    doc : str
        What the file holds (``{p}``/``{P}`` are the prefix in lower/upper case).
    """

    template: str | None
    name: str
    role: str
    doc: str

    def path(self, prefix: str) -> str:
        """Output path for ``prefix``."""
        return self.name.format(p=prefix)

    def describe(self, prefix: str) -> str:
        """The description for ``prefix``."""
        return self.doc.format(p=prefix, P=prefix.upper())


OUTPUT_FILES: tuple[OutputFile, ...] = (
    OutputFile(
        "types.h.jinja",
        "{p}_types.h",
        "header",
        "real type (double, or float with -D{P}_USE_FLOAT), math macros, C API version",
    ),
    OutputFile("params.h.jinja", "{p}_params.h", "header", "parameter struct, sizes"),
    OutputFile(
        "params.c.jinja",
        "{p}_params.c",
        "library",
        "default parameters of the rig",
    ),
    OutputFile("gains.h.jinja", "{p}_gains.h", "header", "gain struct"),
    OutputFile(
        "gains.c.jinja",
        "{p}_gains.c",
        "library",
        "{p}_gains_compute (the analytic gain formulas), default gains",
    ),
    OutputFile(
        "controller.h.jinja",
        "{p}_controller.h",
        "header",
        "state, measurement, reference and output structs, status bits",
    ),
    OutputFile(
        "controller.c.jinja",
        "{p}_controller.c",
        "library",
        "{p}_ctrl_init, {p}_ctrl_step (the fixed-rate controller)",
    ),
    OutputFile("traj.h.jinja", "{p}_traj.h", "header", "plan layout of the planner"),
    OutputFile(
        "traj.c.jinja",
        "{p}_traj.c",
        "library",
        "{p}_traj_plan, {p}_traj_eval (jerk-limited point-to-point planner)",
    ),
    OutputFile(
        "envelope.h.jinja", "{p}_envelope.h", "header", "plan check against the rig's envelope"
    ),
    OutputFile(
        "envelope.c.jinja",
        "{p}_envelope.c",
        "library",
        "{p}_traj_check (does a plan fit the rig's envelope, how much slower would)",
    ),
    OutputFile(
        "startup.h.jinja",
        "{p}_startup.h",
        "header",
        "start-up state, output and settings structs, phases, status bits",
    ),
    OutputFile(
        "startup.c.jinja",
        "{p}_startup.c",
        "library",
        "{p}_startup_step (deflated, braked or mid-stroke rig -> {p}_ctrl_init), "
        "{p}_startup_default_config",
    ),
    OutputFile("plant.h.jinja", "{p}_plant.h", "header", "simulated plant"),
    OutputFile(
        "plant.c.jinja",
        "{p}_plant.c",
        "plant",
        "{p}_plant_rhs and the simulated rig: {p}_truth_rk4_step, {p}_truth_dp54_step, ...",
    ),
    OutputFile(
        "CMakeLists.txt.jinja",
        "CMakeLists.txt",
        "build",
        "CMake: static libraries {p}_controller and {p}_plant, options {P}_USE_FLOAT and "
        "{P}_STRICT_WARNINGS, the example; add_subdirectory() ready",
    ),
    OutputFile(
        "sources.mk.jinja",
        "{p}_sources.mk",
        "build",
        "Make fragment: {P}_CONTROLLER_SRC, {P}_PLANT_SRC, {P}_HEADERS, {P}_INCLUDE_DIRS, "
        "{P}_STRICT_CFLAGS",
    ),
    OutputFile(
        "example_main.c.jinja",
        "examples/main.c",
        "example",
        "fixed-rate loop: {p}_startup_step from a braked rig, planned move, a reaction to "
        "every status bit, against the simulated plant",
    ),
    OutputFile(
        None,
        "MANIFEST.json",
        "manifest",
        "parameter file, its SHA-256, generator digests, tool versions, C API version, "
        "SHA-256 of every file",
    ),
)


def files_of(role: str, prefix: str) -> list[str]:
    """Output paths of one role, in table order.

    Parameters
    ----------
    role : str
        One of :data:`ROLES`.
    prefix : str
        C prefix.

    Returns
    -------
    list of str
        Paths relative to the output directory.
    """
    if role not in ROLES:
        raise ValueError(f"unknown role {role!r} (known: {', '.join(ROLES)})")
    return [f.path(prefix) for f in OUTPUT_FILES if f.role == role]


def help_listing(prefix: str = "pam") -> str:
    """The file list for ``pamgen generate --help``, one line per file."""
    width = max(len(f.path(prefix)) for f in OUTPUT_FILES)
    return "\n".join(f"  {f.path(prefix):{width}s}  {f.describe(prefix)}" for f in OUTPUT_FILES)
