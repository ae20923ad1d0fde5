"""ctypes binding of the C independent plant (``sim/rig/csrc/pam_rig.c``) and its closed loop.

:func:`plant_dll` builds ``pam_rig.c`` alone (the plant's functions, for the checks against
the Python specification); :func:`loop_library` builds it with ``rig_loop.c`` (the plant as a
plant of the closed-loop harness), the harness ``sim/csim/harness.c`` and a generated
controller.  Both are cached in :func:`pamgen.core.resources.cache_dir` under a digest of their
sources, written atomically (concurrent workers never load a half-written library).
"""

from __future__ import annotations

import ctypes
import hashlib
from functools import cache
from pathlib import Path

import numpy as np

from pamgen.codegen.cbuild import compile_c
from pamgen.core.resources import cache_dir, folder
from pamgen.sim.rig.params import N_STATES, NAMES, RigVector


def csrc_dir() -> Path:
    """Directory of the plant's C sources."""
    return folder("sim/rig/csrc")


def build_library(sources: list[Path], include: list[Path], stem: str) -> Path:
    """A shared library of C sources, cached under a digest of them and their headers.

    Parameters
    ----------
    sources : list of Path
        The ``.c`` files.
    include : list of Path
        Include directories (their ``.h`` files enter the digest).
    stem : str
        Name of the library in the cache.

    Returns
    -------
    Path
        The library.
    """
    h = hashlib.sha256()
    for f in sources + sorted(p for d in include for p in d.glob("*.h")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    lib = cache_dir("rig") / f"{stem}-{h.hexdigest()[:16]}.so"
    if not lib.exists():
        compile_c(sources, lib, "double", include=include, opt="-O2")
    return lib


def _check_layout(dll: ctypes.CDLL) -> None:
    dll.pam_rig_field_names.restype = ctypes.c_char_p
    dll.pam_rig_n_params.restype = ctypes.c_int
    dll.pam_rig_sizeof.restype = ctypes.c_int
    names = tuple(dll.pam_rig_field_names().decode().rstrip(",").split(","))
    if names != NAMES or dll.pam_rig_n_params() != len(NAMES):
        raise RuntimeError("sim/rig/csrc/pam_rig.h and pamgen.sim.rig.params.FIELDS disagree")


def _ptr(a: np.ndarray) -> ctypes.c_void_p:
    return ctypes.c_void_p(a.ctypes.data)


class CPlant:
    """The C plant's functions on one parameter vector.

    Parameters
    ----------
    rig : RigVector
        Parameters.
    """

    def __init__(self, rig: RigVector) -> None:
        self.dll = plant_dll()
        self.prm = np.ascontiguousarray(rig.values, float)
        self.rig = np.zeros(self.dll.pam_rig_sizeof() // 8 + 1)  # pam_rig_t storage
        self.dll.pam_rig_prepare(_ptr(self.prm), _ptr(self.rig))

    def rhs(self, x: np.ndarray, u_cmd: float, mass: float, braked: bool = False) -> np.ndarray:
        """``pam_rig_rhs_braked`` (``pam_rig_rhs`` when not braked)."""
        xx, dx = np.ascontiguousarray(x, float), np.zeros(N_STATES)
        self.dll.pam_rig_rhs_braked(
            _ptr(self.rig), _ptr(xx), float(u_cmd), float(mass), int(braked), _ptr(dx)
        )
        return dx

    def valve_flow(self, p: float, spool: float) -> float:
        """``pam_rig_valve_flow``."""
        return float(self.dll.pam_rig_valve_flow(_ptr(self.rig), float(p), float(spool)))

    def advance(
        self,
        x: np.ndarray,
        u_cmd: float,
        mass: float,
        dt: float,
        h0: float | None = None,
        braked: bool = False,
    ) -> tuple[np.ndarray, int, dict[str, float]]:
        """``pam_rig_advance_braked`` over one interval from a fresh integrator memory.

        Returns
        -------
        tuple
            (new state, return code, ``{"n_steps", "n_reject", "n_rhs"}``).
        """
        xx = np.array(x, float)
        it = _Integ()
        self.dll.pam_rig_integ_init(
            ctypes.c_double(0.25 * dt if h0 is None else h0), ctypes.byref(it)
        )
        rc = self.dll.pam_rig_advance_braked(
            _ptr(self.rig),
            _ptr(xx),
            float(u_cmd),
            float(mass),
            int(braked),
            float(dt),
            ctypes.byref(it),
        )
        return xx, int(rc), {"n_steps": it.n_steps, "n_reject": it.n_reject, "n_rhs": it.n_rhs}

    def measure(self, x: np.ndarray, noise_Pa: float = 0.0) -> tuple[float, float]:
        """``pam_rig_measure``."""
        xx = np.ascontiguousarray(x, float)
        z, p = ctypes.c_double(), ctypes.c_double()
        self.dll.pam_rig_measure(
            _ptr(self.rig), _ptr(xx), float(noise_Pa), ctypes.byref(z), ctypes.byref(p)
        )
        return z.value, p.value

    def rest_state(self, z0: float, mass: float | None = None) -> np.ndarray:
        """``pam_rig_rest_state``."""
        x = np.zeros(N_STATES)
        m = self.prm[NAMES.index("mass")] if mass is None else mass
        self.dll.pam_rig_rest_state(_ptr(self.rig), float(z0), float(m), _ptr(x))
        return x


class _Integ(ctypes.Structure):
    _fields_ = [
        ("h", ctypes.c_double),
        ("err_old", ctypes.c_double),
        ("n_steps", ctypes.c_long),
        ("n_reject", ctypes.c_long),
        ("n_rhs", ctypes.c_long),
    ]


@cache
def plant_dll() -> ctypes.CDLL:
    """The plant alone, built and bound (cached per process)."""
    src = csrc_dir()
    dll = ctypes.CDLL(str(build_library([src / "pam_rig.c"], [src], "libpamrig")))
    _check_layout(dll)
    d, vp = ctypes.c_double, ctypes.c_void_p
    dll.pam_rig_rhs.argtypes = [vp, vp, d, d, vp]
    dll.pam_rig_rhs.restype = None
    dll.pam_rig_valve_flow.argtypes = [vp, d, d]
    dll.pam_rig_valve_flow.restype = d
    dll.pam_rig_advance.argtypes = [vp, vp, d, d, d, vp]
    dll.pam_rig_advance.restype = ctypes.c_int
    dll.pam_rig_advance_braked.argtypes = [vp, vp, d, d, ctypes.c_int, d, vp]
    dll.pam_rig_advance_braked.restype = ctypes.c_int
    dll.pam_rig_rhs_braked.argtypes = [vp, vp, d, d, ctypes.c_int, vp]
    dll.pam_rig_rhs_braked.restype = None
    dll.pam_rig_measure.argtypes = [vp, vp, d, vp, vp]
    dll.pam_rig_rest_state.argtypes = [vp, d, d, vp]
    dll.pam_rig_integ_init.argtypes = [d, vp]
    dll.pam_rig_prepare.argtypes = [vp, vp]
    return dll


def loop_library(generated: Path) -> Path:
    """Build (or find) the closed-loop library for a generated controller directory."""
    src, hn = csrc_dir(), folder("sim/csim")
    gen = sorted(Path(generated).glob("*.c"))
    sources = [hn / "harness.c", src / "rig_loop.c", src / "pam_rig.c", *gen]
    return build_library(sources, [src, hn, Path(generated)], "librigloop")
