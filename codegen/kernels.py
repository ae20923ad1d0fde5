"""Which symbolic functions become which C functions, and how their arguments bind to structs.

This is the codegen *configuration*: for every kernel it names the C function, its arguments
and, for each nonzero of each CasADi input/output, the C expression it binds to.  The struct
field names come from the same layouts the math uses (:mod:`pamgen.model.parameters`,
:mod:`pamgen.model.gains`, :mod:`pamgen.model.signals`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from pamgen.model import signals as sg
from pamgen.model.gains import GAIN_FIELDS
from pamgen.model.parameters import runtime_fields
from pamgen.printer import PrintedKernel, print_kernel


@dataclass(frozen=True)
class CArg:
    """One C argument of a kernel and the expression of each of its scalars.

    Attributes
    ----------
    decl : str
        C declaration, e.g. ``const pam_params_t *prm``; empty for values reached through
        another argument (``gains->derived[i]``), which add no parameter.
    name : str
        Argument name (for ``(void)name;`` when unused).
    bindings : list of str
        C rvalue (inputs) or lvalue (outputs) per nonzero.
    """

    decl: str
    name: str
    bindings: list[str]


@dataclass(frozen=True)
class KernelSpec:
    """A symbolic function together with its C signature."""

    c_name: str
    doc: str
    fn: ca.Function
    inputs: list[CArg]
    outputs: list[CArg]
    inplace: dict[int, int] | None = None


@dataclass(frozen=True)
class EmittedKernel:
    """A kernel ready for the templates: signature, unused arguments and body."""

    c_name: str
    doc: str
    signature: str
    unused: list[str]
    body: list[str]
    n_ops: int


class Naming:
    """All C names derived from one symbol prefix (acados style: one prefix on everything)."""

    def __init__(self, prefix: str) -> None:
        if not prefix.isidentifier() or prefix != prefix.lower():
            raise ValueError(f"prefix must be a lower-case C identifier, got {prefix!r}")
        self.p = prefix
        self.P = prefix.upper()
        self.real = f"{prefix}_real"

    def t(self, name: str) -> str:
        """Struct type name, e.g. ``pam_params_t``."""
        return f"{self.p}_{name}_t"


def params_arg(nm: Naming, name: str = "prm") -> CArg:
    """Parameter-struct input argument."""
    return CArg(
        f"const {nm.t('params')} *{name}", name, [f"{name}->{sf.c_ref}" for sf in runtime_fields()]
    )


def gains_bindings(name: str) -> list[str]:
    """``name->K[0]``, ... in :data:`GAIN_FIELDS` order."""
    return [f"{name}->{g.name}[{j}]" for g in GAIN_FIELDS for j in range(g.length)]


def signal_arg(
    nm: Naming, type_name: str, layout: tuple[sg.Signal, ...], name: str, const: bool
) -> CArg:
    """Struct argument bound field by field to a signal layout."""
    q = "const " if const else ""
    return CArg(f"{q}{nm.t(type_name)} *{name}", name, [f"{name}->{s.name}" for s in layout])


def array_arg(nm: Naming, name: str, n: int, const: bool) -> CArg:
    """Plain real array argument."""
    q = "const " if const else ""
    return CArg(f"{q}{nm.real} {name}[{n}]", name, [f"{name}[{i}]" for i in range(n)])


def scalar_in(nm: Naming, name: str) -> CArg:
    """Real scalar passed by value."""
    return CArg(f"{nm.real} {name}", name, [name])


def scalar_out(nm: Naming, name: str) -> CArg:
    """Real scalar returned through a pointer."""
    return CArg(f"{nm.real} *{name}", name, [f"*{name}"])


def emit_kernel(spec: KernelSpec, nm: Naming) -> EmittedKernel:
    """Print one kernel through :func:`pamgen.printer.print_kernel`.

    Parameters
    ----------
    spec : KernelSpec
        The function and its bindings.
    nm : Naming
        Prefix-derived names.

    Returns
    -------
    EmittedKernel
        Signature, unused arguments and body lines.
    """
    printed: PrintedKernel = print_kernel(
        spec.fn,
        [a.bindings for a in spec.inputs],
        [a.bindings for a in spec.outputs],
        nm.P,
        nm.real,
        spec.inplace,
    )
    args = spec.inputs + spec.outputs
    # an argument without a declaration is bound through another one's pointer (the derived
    # constants live in the gains struct): no parameter of its own
    unused = [a.name for i, a in enumerate(spec.inputs) if i not in printed.used_inputs and a.decl]
    sig = f"void {nm.p}_{spec.c_name}({', '.join(a.decl for a in args if a.decl)})"
    return EmittedKernel(spec.c_name, spec.doc, sig, unused, printed.lines, printed.n_ops)
