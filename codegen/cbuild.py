"""Compile generated C and call it from Python through ctypes (software-in-the-loop).

The generated structs contain only ``<prefix>_real`` members, so each is passed as a flat real
array in the layout of :mod:`pamgen.model.signals`, :mod:`pamgen.model.gains` and
:mod:`pamgen.model.parameters`.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.codegen.cflags import STRICT_FLAGS
from pamgen.codegen.objcache import CompileError, cached_object
from pamgen.model import signals as sg
from pamgen.model.parameters import runtime_fields

__all__ = ["STRICT_FLAGS", "BuildError", "GeneratedController", "build_generated", "compile_c"]


class BuildError(RuntimeError):
    """The C compiler failed; the message holds its command line and output."""


def compiler() -> str:
    """Path of the host C compiler (``cc`` or ``gcc``)."""
    for name in ("cc", "gcc"):
        found = shutil.which(name)
        if found:
            return found
    raise BuildError("no C compiler (cc or gcc) on PATH")


def compile_c(
    sources: Sequence[Path],
    output: Path,
    precision: str,
    *,
    shared: bool = True,
    include: Sequence[Path] = (),
    extra: Sequence[str] = (),
    opt: str = "-O2",
    prefix: str = "pam",
) -> Path:
    """Compile C sources with the strict warning set, without FMA contraction, and link them.

    Objects come from :mod:`pamgen.codegen.objcache`: a source compiled before with the same flags,
    compiler and headers is not compiled again.

    Parameters
    ----------
    sources : sequence of Path
        ``.c`` files.
    output : Path
        Shared library or executable to write.
    precision : {"double", "float"}
        ``float`` defines ``<PREFIX>_USE_FLOAT``.
    shared : bool
        Build a shared library (``-shared``) instead of an executable (objects are always
        position independent).
    include : sequence of Path
        Include directories.
    extra : sequence of str
        Further compile flags.
    opt : str
        Optimisation flag.
    prefix : str
        C symbol prefix of the generated code.

    Returns
    -------
    Path
        ``output``.

    Raises
    ------
    BuildError
        With the compiler's diagnostics.
    """
    if precision not in ("double", "float"):
        raise ValueError(f"precision must be 'double' or 'float', got {precision!r}")
    cc = compiler()
    # no a * b + c contracted into an FMA: the C must round as CasADi's evaluator and the
    # other builds do (GCC does not contract in ISO C mode; Clang 14 and later do by default)
    flags = [*STRICT_FLAGS, opt, "-fPIC", "-ffp-contract=off", *extra]
    if precision == "float":
        flags.append(f"-D{prefix.upper()}_USE_FLOAT")
    try:  # every object once per content and flags (pamgen.codegen.objcache), then one link
        objects = [cached_object(cc, flags, Path(s), list(include)) for s in sources]
    except CompileError as exc:
        raise BuildError(str(exc)) from None
    # linked under a name of this process and thread, then renamed: a process that loads
    # ``output`` while another rebuilds it sees the old library or the new one, never half
    tmp = output.with_name(f".{output.name}.{os.getpid()}.{threading.get_ident()}")
    cmd = [cc, *(["-shared"] if shared else []), *map(str, objects), "-o", str(tmp), "-lm"]
    output.parent.mkdir(parents=True, exist_ok=True)
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise BuildError(f"{' '.join(cmd)}\n{res.stdout}{res.stderr}")
    os.replace(tmp, output)
    return output


class GeneratedController:
    """ctypes binding of a compiled generated controller library.

    Parameters
    ----------
    library : Path
        Shared library built from the generated ``.c`` files.
    precision : {"double", "float"}
        Real type the library was built with.
    prefix : str
        C symbol prefix.
    """

    def __init__(
        self, library: Path, precision: str, prefix: str = "pam", n_derived: int = 0
    ) -> None:
        self.lib = ctypes.CDLL(str(library))
        self.real = ctypes.c_float if precision == "float" else ctypes.c_double
        self.dtype = np.float32 if precision == "float" else np.float64
        self.prefix = prefix
        self.n_prm = len(runtime_fields())
        from pamgen.model.gains import gain_size  # SymPy: only when a controller is bound

        self.n_gains = gain_size()
        self.n_derived = n_derived  # pam_gains_t.derived[], after the gains
        ptr = ctypes.c_void_p
        self._fn("gains_compute", ctypes.c_uint, [ptr, ptr])
        self._fn("kernel_gains", None, [ptr, ptr, ptr])
        self._fn("gains_derive", None, [ptr, ptr])
        self._fn("ctrl_init", ctypes.c_uint, [ptr, ptr, ptr, ptr, ctypes.c_uint, ptr])
        self._fn("ctrl_ack", ctypes.c_uint, [ptr, ptr, ptr, ptr, ptr, ctypes.c_uint])
        self._fn("ctrl_step", ctypes.c_uint, [ptr] * 6)
        self._fn("kernel_valve_flow", None, [ptr] * 4)
        self._fn("kernel_ctrl_update", None, [ptr] * 12)
        self._fn("kernel_ref_governor", None, [ptr] * 9)
        self._fn("kernel_ref_governor_rest", None, [ptr] * 5)
        self._fn("kernel_ref_governor_idle", None, [ptr] * 5)
        self._fn("kernel_ref_governor_at_rest", None, [ptr] * 6)
        r = self.real
        self._fn("kernel_ctrl_output", None, [ptr, ptr, r, r, r, r, ptr, ptr])
        self._fn("plant_rhs", None, [ptr, ptr, self.real, ptr])
        r = self.real
        self._fn("truth_rk4_step", None, [ptr, ptr, r, r, r, r, ptr])
        self._fn("truth_rhs", None, [ptr, ptr, r, r, r, ptr])
        self._fn("truth_dp54_derived", None, [ptr, r, r, ptr])
        self._fn("truth_dp54_step", None, [ptr, ptr, ptr, ptr, r, r, r, r, ptr, ptr, ptr])
        self._fn("truth_sample_start", None, [ptr, ptr, r, r, r, ptr, ptr])
        self._fn("traj_plan", None, [r, r, r, r, r, ptr])
        self._fn("traj_replan", None, [ptr, r, r, r, r, ptr])
        self._fn("traj_eval", None, [ptr, r, ptr])
        self._fn("kernel_move_margin", None, [ptr, ptr, r, ptr])
        self._fn("traj_check", ctypes.c_int, [ptr, ptr, ptr])
        self._fn("equilibrium_pressure", r, [ptr, r, r])

    @staticmethod
    def _plan_size() -> int:
        from pamgen.model.trajectory import PLAN_SIZE  # CasADi: only for the planner bindings

        return PLAN_SIZE

    def _fn(self, name: str, restype: object, argtypes: list[object]) -> None:
        f = getattr(self.lib, f"{self.prefix}_{name}")
        f.restype, f.argtypes = restype, argtypes
        setattr(self, f"_c_{name}", f)

    def buf(self, values: Sequence[float] | np.ndarray | int) -> np.ndarray:
        """Contiguous real array for passing to C (a length gives zeros)."""
        if isinstance(values, int):
            return np.zeros(values, self.dtype)
        return np.ascontiguousarray(np.asarray(values, dtype=self.dtype))

    def symbol(self, name: str, length: int) -> np.ndarray:
        """Copy of an exported constant array/struct of ``length`` reals (e.g. default_gains)."""
        arr = (self.real * length).in_dll(self.lib, f"{self.prefix}_{name}")
        return np.array(arr[:], dtype=np.float64)

    @staticmethod
    def _p(a: np.ndarray) -> int:
        return a.ctypes.data

    def gains(self, prm: Sequence[float]) -> np.ndarray:
        """``<prefix>_gains_compute`` on a flat parameter vector; returns the gains.

        The status is not returned: use :meth:`gains_status` where it matters.
        """
        return self.gains_status(prm)[0]

    def gains_status(self, prm: Sequence[float]) -> tuple[np.ndarray, int]:
        """``<prefix>_gains_compute``: the gains and the returned status bits."""
        p, g = self.buf(prm), self.buf(self.n_gains + self.n_derived)
        status = self._c_gains_compute(self._p(p), self._p(g))
        return g[: self.n_gains].astype(float), int(status)

    def gains_struct(self, prm: Sequence[float], gains: Sequence[float]) -> np.ndarray:
        """A whole ``<prefix>_gains_t``: the gains, then ``<prefix>_gains_derive``'s constants."""
        p, g = self.buf(prm), self.buf(self.n_gains + self.n_derived)
        g[: self.n_gains] = np.asarray(gains, dtype=self.dtype)[: self.n_gains]
        self._c_gains_derive(self._p(p), self._p(g))
        return g

    def init(
        self, prm: np.ndarray, gains: np.ndarray, meas: Sequence[float], ref: Sequence[float]
    ) -> np.ndarray:
        """``<prefix>_ctrl_init`` (unbraked); returns the state (:meth:`start`: and the status)."""
        return self.start(prm, gains, meas, ref)[0]

    def start(
        self,
        prm: np.ndarray,
        gains: np.ndarray,
        meas: Sequence[float],
        ref: Sequence[float],
        braked: bool = False,
    ) -> tuple[np.ndarray, int]:
        """``<prefix>_ctrl_init``; returns (state, start-up bits)."""
        st = self.buf(len(sg.CONTROLLER_STATE))
        p, g, y, r = self.buf(prm), self.gains_struct(prm, gains), self.buf(meas), self.buf(ref)
        status = self._c_ctrl_init(
            self._p(p), self._p(g), self._p(y), self._p(r), int(bool(braked)), self._p(st)
        )
        return st.astype(float), int(status)

    def ack(
        self,
        prm: np.ndarray,
        gains: np.ndarray,
        state: np.ndarray,
        meas: Sequence[float],
        ref: Sequence[float],
        braked: bool = False,
    ) -> tuple[np.ndarray, int]:
        """``<prefix>_ctrl_ack``; returns (state after the call, start-up bits that refused)."""
        st = self.buf(state).copy()
        p, g, y, r = self.buf(prm), self.gains_struct(prm, gains), self.buf(meas), self.buf(ref)
        status = self._c_ctrl_ack(
            self._p(p), self._p(g), self._p(st), self._p(y), self._p(r), int(bool(braked))
        )
        return st.astype(float), int(status)

    def step(
        self,
        prm: np.ndarray,
        gains: np.ndarray,
        state: np.ndarray,
        meas: Sequence[float],
        ref: Sequence[float],
    ) -> tuple[float, np.ndarray, np.ndarray, int]:
        """``<prefix>_ctrl_step``; returns (voltage, new state, diagnostics, status)."""
        st = self.buf(state).copy()
        out = self.buf(1 + len(sg.DIAG))
        p, g, y, r = self.buf(prm), self.gains_struct(prm, gains), self.buf(meas), self.buf(ref)
        status = self._c_ctrl_step(
            self._p(p), self._p(g), self._p(st), self._p(y), self._p(r), self._p(out)
        )
        return float(out[0]), st.astype(float), out[1:].astype(float), int(status)

    def valve_flow(
        self, prm: np.ndarray, gains: np.ndarray, meas: Sequence[float], struct: Any = None
    ) -> np.ndarray:
        """``<prefix>_kernel_valve_flow``: the valve's full (inflow, outflow) at ``meas``, kg/s.

        ``struct``: a :meth:`gains_struct` of ``prm`` and ``gains`` made once for many calls.
        """
        g = self.gains_struct(prm, gains) if struct is None else struct
        p, y, flow = self.buf(prm), self.buf(meas), self.buf(2)
        self._c_kernel_valve_flow(self._p(p), self._p(g), self._p(y), self._p(flow))
        return flow

    def update(
        self,
        prm: np.ndarray,
        gains: np.ndarray,
        state: np.ndarray,
        meas: Sequence[float],
        ref: Sequence[float],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, float]:
        """``<prefix>_kernel_ctrl_update``: (e_V, state, diag, status, direct, u_direct).

        ``e_V`` as a one-element array (the kernel's effective voltage, V), like the
        reference's ``update`` output.

        Its ``valve_flow`` input is ``<prefix>_kernel_valve_flow`` of ``meas``, as in
        ``<prefix>_ctrl_step``.
        """
        p, s, y, r = (self.buf(x) for x in (prm, state, meas, ref))
        g = self.gains_struct(prm, gains)
        flow = self.valve_flow(prm, gains, meas, g)
        e_v, st, out = self.buf(1), self.buf(len(sg.STATE)), self.buf(1 + len(sg.DIAG))
        status, direct, u_direct = self.buf(1), self.buf(1), self.buf(1)
        self._c_kernel_ctrl_update(
            *(self._p(a) for a in (p, g, s, y, r, flow, e_v, st, out, status, direct, u_direct))
        )
        return (
            e_v.astype(float),
            st.astype(float),
            out[1:].astype(float),
            float(status[0]),
            float(direct[0]),
            float(u_direct[0]),
        )

    def _with_governor_state(self, gov_state: np.ndarray) -> np.ndarray:
        """A CONTROLLER_STATE buffer with ``gov_state`` in its governor fields, zeros elsewhere.

        The governor's kernels read and write only those fields.
        """
        st = self.buf(len(sg.CONTROLLER_STATE))
        st[len(sg.STATE) :] = self.buf(gov_state)
        return st

    def governor(
        self,
        prm: np.ndarray,
        gains: np.ndarray,
        gov_state: np.ndarray,
        meas: Sequence[float],
        ref: Sequence[float],
        struct: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """``<prefix>_kernel_ref_governor``: (governed reference, governor state, status).

        ``struct``: a :meth:`gains_struct` of ``prm`` and ``gains`` made once for many calls.
        Its ``valve_flow`` input is ``<prefix>_kernel_valve_flow`` of ``meas``, as in
        ``<prefix>_ctrl_step``.
        """
        st = self._with_governor_state(gov_state)
        g = self.gains_struct(prm, gains) if struct is None else struct
        p, y, r = self.buf(prm), self.buf(meas), self.buf(ref)
        flow = self.valve_flow(prm, gains, meas, g)
        ref_gov, status = self.buf(len(sg.REF)), self.buf(1)
        args = (p, g, st, y, r, flow, ref_gov, st, status)
        self._c_kernel_ref_governor(*(self._p(a) for a in args))
        return ref_gov.astype(float), st[len(sg.STATE) :].astype(float), float(status[0])

    def governor_rest(
        self,
        prm: np.ndarray,
        gains: np.ndarray,
        gov_state: np.ndarray,
        ref: Sequence[float],
        struct: np.ndarray | None = None,
    ) -> float:
        """``<prefix>_kernel_ref_governor_rest``: 1 at a sample at rest, else 0."""
        return self._governor_flag(
            self._c_kernel_ref_governor_rest, prm, gains, gov_state, ref, struct
        )

    def governor_idle(
        self,
        prm: np.ndarray,
        gains: np.ndarray,
        gov_state: np.ndarray,
        ref: Sequence[float],
        struct: np.ndarray | None = None,
    ) -> float:
        """``<prefix>_kernel_ref_governor_idle``: 1 where the governor is idle, else 0."""
        return self._governor_flag(
            self._c_kernel_ref_governor_idle, prm, gains, gov_state, ref, struct
        )

    def _governor_flag(
        self,
        fn: Any,
        prm: np.ndarray,
        gains: np.ndarray,
        gov_state: np.ndarray,
        ref: Sequence[float],
        struct: np.ndarray | None,
    ) -> float:
        """A governor test of (prm, gains, state, ref) -> flag: its flag."""
        st = self._with_governor_state(gov_state)
        g = self.gains_struct(prm, gains) if struct is None else struct
        flag = self.buf(1)
        fn(*(self._p(a) for a in (self.buf(prm), g, st, self.buf(ref), flag)))
        return float(flag[0])

    def governor_at_rest(
        self, prm: np.ndarray, gov_state: np.ndarray, ref: Sequence[float]
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """``<prefix>_kernel_ref_governor_at_rest``: (governed reference, governor state, status).

        The state is updated in place, as ``<prefix>_ctrl_step`` does.
        """
        st = self._with_governor_state(gov_state)
        ref_gov, status = self.buf(len(sg.REF)), self.buf(1)
        args = (self.buf(prm), st, self.buf(ref), ref_gov, st, status)
        self._c_kernel_ref_governor_at_rest(*(self._p(a) for a in args))
        return ref_gov.astype(float), st[len(sg.STATE) :].astype(float), float(status[0])

    def output(
        self,
        prm: np.ndarray,
        e_V: float,
        status: float,
        direct: float,
        u_direct: float,
        struct: np.ndarray | None = None,
    ) -> tuple[float, float]:
        """``<prefix>_kernel_ctrl_output``; returns (voltage, status).

        Its derived constants from ``struct`` (a :meth:`gains_struct` of ``prm``), made from
        ``prm`` when it is omitted.
        """
        g = self.gains_struct(prm, self.gains(prm)) if struct is None else struct
        p, u, s = self.buf(prm), self.buf(1), self.buf(1)
        self._c_kernel_ctrl_output(
            self._p(p), self._p(g), e_V, status, direct, u_direct, self._p(u), self._p(s)
        )
        return float(u[0]), float(s[0])

    def plant(self, prm: np.ndarray, x: Sequence[float], u: float) -> np.ndarray:
        """``<prefix>_plant_rhs``; returns dx/dt."""
        p, xx, dx = self.buf(prm), self.buf(x), self.buf(3)
        self._c_plant_rhs(self._p(p), self._p(xx), u, self._p(dx))
        return dx.astype(float)

    def truth_step(
        self, x: Sequence[float], u: float, prm: np.ndarray, mass: float, tau: float, h: float
    ) -> np.ndarray:
        """``<prefix>_truth_rk4_step``; returns the next truth state."""
        xx, p, xn = self.buf(x), self.buf(prm), self.buf(4)
        self._c_truth_rk4_step(self._p(p), self._p(xx), u, mass, tau, h, self._p(xn))
        return xn.astype(float)

    def truth_dp54(
        self,
        prm: np.ndarray,
        x: Sequence[float],
        k1: Sequence[float],
        u: float,
        mass: float,
        tau: float,
        h: float,
        n_derived: int,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``<prefix>_truth_dp54_derived`` then ``_step``; returns (x_next, k_next, x_err)."""
        p, d = self.buf(prm), self.buf(n_derived)
        self._c_truth_dp54_derived(self._p(p), mass, tau, self._p(d))
        xx, kk, xn, kn, e = self.buf(x), self.buf(k1), self.buf(4), self.buf(4), self.buf(4)
        self._c_truth_dp54_step(
            self._p(p), self._p(d), self._p(xx), self._p(kk), u, mass, tau, h,
            self._p(xn), self._p(kn), self._p(e),
        )  # fmt: skip
        return xn.astype(float), kn.astype(float), e.astype(float)

    def truth_sample_start(
        self, prm: np.ndarray, x: Sequence[float], u: float, tau: float, dt: float
    ) -> tuple[np.ndarray, float]:
        """``<prefix>_truth_sample_start``; returns (events, spool_rate)."""
        p, xx, ev, rate = self.buf(prm), self.buf(x), self.buf(2), self.buf(1)
        self._c_truth_sample_start(self._p(p), self._p(xx), u, tau, dt, self._p(ev), self._p(rate))
        return ev.astype(float), float(rate[0])

    def traj_plan(self, z0: float, z1: float, v: float, a: float, j: float) -> np.ndarray:
        """``<prefix>_traj_plan``; returns the plan vector."""
        plan = self.buf(self._plan_size())
        self._c_traj_plan(z0, z1, v, a, j, self._p(plan))
        return plan.astype(float)

    def equilibrium_pressure(self, prm: np.ndarray, z: float, mass: float) -> float:
        """``<prefix>_equilibrium_pressure``; absolute pressure, Pa."""
        p = self.buf(prm)
        return float(self._c_equilibrium_pressure(self._p(p), z, mass))

    def traj_replan(
        self, now: Sequence[float], z1: float, v: float, a: float, j: float
    ) -> np.ndarray:
        """``<prefix>_traj_replan`` from ``now = [z, zdot, zddot, zdddot]``; returns the plan."""
        ref, plan = self.buf(now), self.buf(self._plan_size())
        self._c_traj_replan(self._p(ref), z1, v, a, j, self._p(plan))
        return plan.astype(float)

    def move_margin(self, prm: np.ndarray, ref: Sequence[float], speed: float) -> float:
        """``<prefix>_kernel_move_margin``."""
        p, rr, m = self.buf(prm), self.buf(ref), self.buf(1)
        self._c_kernel_move_margin(self._p(p), self._p(rr), speed, self._p(m))
        return float(m[0])

    def traj_check(self, prm: np.ndarray, plan: Sequence[float]) -> tuple[int, np.ndarray]:
        """``<prefix>_traj_check``; returns (code, [slowdown, margin, t_worst_s])."""
        p, pl, res = self.buf(prm), self.buf(plan), self.buf(3)
        code = self._c_traj_check(self._p(p), self._p(pl), self._p(res))
        return int(code), res.astype(float)

    def traj_eval(self, plan: Sequence[float], t: float) -> np.ndarray:
        """``<prefix>_traj_eval``; returns [z, zdot, zddot, zdddot]."""
        pl, ref = self.buf(plan), self.buf(4)
        self._c_traj_eval(self._p(pl), t, self._p(ref))
        return ref.astype(float)


def build_generated(
    src: Path, build_dir: Path, precision: str, prefix: str = "pam"
) -> GeneratedController:
    """Compile every ``.c`` of a generated directory into a library and bind it.

    Parameters
    ----------
    src : Path
        Directory written by ``pamgen generate``.
    build_dir : Path
        Where to put the library.
    precision : {"double", "float"}
        Real type.
    prefix : str
        C symbol prefix.

    Returns
    -------
    GeneratedController
        The binding.
    """
    lib = compile_c(
        sorted(src.glob("*.c")),
        build_dir / f"lib{prefix}_{precision}.so",
        precision,
        include=[src],
        prefix=prefix,
    )
    n_derived = header_macro(src / f"{prefix}_gains.h", f"{prefix.upper()}_N_DERIVED")
    return GeneratedController(lib, precision, prefix, n_derived)


def header_macro(header: Path, name: str) -> int:
    """The integer value of ``#define NAME value`` in a generated header.

    Parameters
    ----------
    header : Path
        The header file.
    name : str
        Macro name, prefix included.

    Returns
    -------
    int
        Its value.

    Raises
    ------
    BuildError
        When the header does not define it.
    """
    macro = f"#define {name} "
    for ln in header.read_text(encoding="utf-8").splitlines():
        if ln.startswith(macro):
            return int(ln.split()[2].rstrip("uUlL"))
    raise BuildError(f"{header} has no {macro.strip()}")
