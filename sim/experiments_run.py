"""The generated identification experiments on the simulated rig, built for the host and run.

The experiment C of ``pamgen experiments`` and the controller of ``pamgen generate`` (the same
parameter file), the firmware's experiment loop (``firmware_c/app/exp_loop.c``), the port's
time base (``firmware_c/port/posix``) and the simulated board on the independent plant
(``sim/rig/csrc/hal_rig.c``: fixtures, operator, UART) are compiled into one executable by
:func:`pamgen.codegen.cbuild.compile_c` (the strict warning set); :func:`run_experiments` writes
the plant's parameter vector, runs it and returns the log it wrote.
"""

from __future__ import annotations

import hashlib
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pamgen.codegen.cbuild import compile_c
from pamgen.core.resources import cache_dir, folder
from pamgen.sim.rig.params import RigVector

#: the experiment application's own C sources, by repository folder
APP_SOURCES = (
    ("sim/rig/csrc", "exp_sim_main.c"),
    ("sim/rig/csrc", "hal_rig.c"),
    ("sim/rig/csrc", "pam_rig.c"),
    ("firmware_c/app", "exp_loop.c"),
    ("firmware_c/port/posix", "timebase.c"),
)
INCLUDES = ("sim/rig/csrc", "firmware_c/app", "firmware_c/hal")


class ExperimentRunError(RuntimeError):
    """The simulated experiments did not complete (the summary and the output say why)."""


@dataclass(frozen=True)
class ExperimentRun:
    """What a simulated run of the experiments produced.

    Attributes
    ----------
    log : Path
        The binary log (what the UART sent).
    summary : dict of str to float
        The program's summary line (ticks, result, abort, sent/dropped bytes, ...).
    output : str
        Its whole standard output and error.
    returncode : int
        0 when the program completed.
    wall_s : float
        Wall-clock time of the run, s.
    """

    log: Path
    summary: dict[str, float]
    output: str
    returncode: int
    wall_s: float

    @property
    def rig_time_s(self) -> float:
        """Simulated time: samples times the sample period, s."""
        return self.summary.get("ticks", 0.0) * self.summary.get("period_us", 0.0) * 1e-6


def build_host(generated: Path, experiments: Path, precision: str = "double") -> Path:
    """Compile the experiment application for the host (cached by its sources).

    Parameters
    ----------
    generated : Path
        Output of ``pamgen generate`` (the controller).
    experiments : Path
        Output of ``pamgen experiments`` for the same parameter file.
    precision : {"double", "float"}
        Real type of the firmware.

    Returns
    -------
    Path
        The executable.
    """
    sources = [folder(d) / f for d, f in APP_SOURCES]
    sources += sorted(Path(experiments).glob("*.c")) + sorted(Path(generated).glob("*.c"))
    include = [folder(d) for d in INCLUDES] + [Path(experiments), Path(generated)]
    h = hashlib.sha256(precision.encode())
    for f in sources + sorted(p for d in include for p in d.glob("*.h")):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    exe = cache_dir("experiments") / f"pamexp-{precision}-{h.hexdigest()[:16]}"
    if not exe.exists():
        compile_c(sources, exe, precision, shared=False, include=include)
    return exe


def parse_summary(text: str) -> dict[str, float]:
    """The ``summary key=value ...`` line of the application's output."""
    for line in text.splitlines():
        if line.startswith("summary "):
            return {k: float(v) for k, v in (w.split("=", 1) for w in line.split()[1:])}
    raise ExperimentRunError(f"no summary line in the experiments' output:\n{text[-2000:]}")


def run_experiments(
    exe: Path,
    rig: RigVector,
    log: Path,
    *,
    seed: int = 1,
    noise_Pa: float | None = None,
    first_experiment: int = 0,
    max_ticks: int = 0,
    link_bytes_per_s: float = 11520.0,
    abort_at_ask: int = 0,
    load_factor: float = 1.0,
    p_stuck_above_m: float | None = None,
    timeout_s: float = 600.0,
) -> ExperimentRun:
    """Run the experiments on the independent plant ``rig``; the log goes to ``log``.

    Parameters
    ----------
    exe : Path
        From :func:`build_host`.
    rig : RigVector
        The plant (its effects included).
    log : Path
        The log file to write.
    seed : int
        Seed of the pressure noise.
    noise_Pa : float, optional
        Its standard deviation (default: the parameter file's ``sensors.pressure_noise_Pa``).
    first_experiment : int
        Resume at this experiment (0: from the start).
    max_ticks : int
        Stop after this many samples (0: when the program ends).
    link_bytes_per_s : float
        The UART's rate (0: unlimited).
    abort_at_ask : int
        The simulated operator answers "abort" to this request (1-based; 0: never).
    load_factor : float
        The simulated operator sets this many times the load asked (1: the right load).
    p_stuck_above_m : float, optional
        The pressure reading sticks at its value from the first sample the trolley is above
        this position, m (a failed sensor; default: never).
    timeout_s : float
        Wall-clock limit.

    Returns
    -------
    ExperimentRun
        The log and the summary (also when the program aborted: ``returncode`` 1).
    """
    log = Path(log)
    log.parent.mkdir(parents=True, exist_ok=True)
    rig_file = log.with_suffix(".rig.bin")
    np.ascontiguousarray(rig.values, dtype="=f8").tofile(rig_file)
    args = [
        str(exe),
        str(rig_file),
        str(log),
        "--seed",
        str(seed),
        "--first-experiment",
        str(first_experiment),
        "--max-ticks",
        str(max_ticks),
        "--link-bytes-per-s",
        repr(link_bytes_per_s),
        "--abort-at-ask",
        str(abort_at_ask),
    ]
    if noise_Pa is not None:
        args += ["--noise", repr(noise_Pa)]
    if load_factor != 1.0:
        args += ["--load-factor", repr(load_factor)]
    if p_stuck_above_m is not None:
        args += ["--p-stuck-above", repr(p_stuck_above_m)]
    t0 = time.perf_counter()
    res = subprocess.run(args, capture_output=True, text=True, check=False, timeout=timeout_s)
    wall = time.perf_counter() - t0
    out = res.stdout + res.stderr
    return ExperimentRun(log, parse_summary(out), out, res.returncode, wall)
