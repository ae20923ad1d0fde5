"""Which symbolic functions become which C functions, and how their arguments bind to structs.

This is the codegen *configuration*: for every kernel it names the C function, its arguments
and, for each nonzero of each CasADi input/output, the C expression it binds to.  The struct
field names come from the same layouts the math uses (:mod:`pamgen.model.parameters`,
:mod:`pamgen.model.gains`, :mod:`pamgen.model.signals`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from pamgen.codegen.kernel_cache import printed as print_cached
from pamgen.codegen.printer import PrintedKernel
from pamgen.model import signals as sg
from pamgen.model.gains import GAIN_FIELDS
from pamgen.model.parameters import runtime_fields

#: column limit of the generated C (issue 18): signatures and doc comments wrap here
C_COLUMNS = 100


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
    doc : str
        What the argument is, with its unit and the equation or field it comes from (the
        generated per-argument documentation).
    shape : str
        Its shape in C terms: ``scalar``, ``[PAM_N_VALVE_FLOW]`` or the struct type.
    """

    decl: str
    name: str
    bindings: list[str]
    doc: str = ""
    shape: str = "scalar"


@dataclass(frozen=True)
class KernelSpec:
    """A symbolic function together with its C signature."""

    c_name: str
    doc: str
    fn: ca.Function
    inputs: list[CArg]
    outputs: list[CArg]
    inplace: dict[int, int] | None = None
    trace: tuple[tuple[str, str], ...] = ()
    """``(section, name)`` of the first outputs of ``fn``
    (:func:`pamgen.codegen.printer.print_kernel`)."""
    source: str = ""
    """The model function that builds ``fn`` (``module.function``), named in the C comment."""
    guard_regions: bool = True
    """Guarded blocks for the work of a select's one branch (:mod:`pamgen.codegen.printer_regions`):
    off for a kernel run once, where a branch saves nothing per sample and costs the static
    analysis its value flow."""


@dataclass(frozen=True)
class EmittedKernel:
    """A kernel ready for the templates: signature, unused arguments and body."""

    c_name: str
    doc: str
    signature: str
    unused: list[str]
    body: list[str]
    n_ops: int
    doc_lines: tuple[str, ...] = ()
    """Doxygen block (without indentation): the doc, ``@param`` per argument, the source."""
    source: str = ""
    """The model function (``module.function``) the kernel is printed from."""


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
        f"const {nm.t('params')} *{name}",
        name,
        [f"{name}->{sf.c_ref}" for sf in runtime_fields()],
        f"rig parameters ({nm.P}_N_PARAMS values, SI units per field; the parameter file)",
        nm.t("params"),
    )


def gains_bindings(name: str) -> list[str]:
    """``name->K[0]``, ... in :data:`GAIN_FIELDS` order."""
    return [f"{name}->{g.name}[{j}]" for g in GAIN_FIELDS for j in range(g.length)]


def gains_arg(nm: Naming, const: bool, doc: str) -> CArg:
    """The gains struct (``{P}_N_GAINS`` gains and the derived constants)."""
    q = "const " if const else ""
    return CArg(f"{q}{nm.t('gains')} *gains", "gains", gains_bindings("gains"), doc, nm.t("gains"))


def signal_arg(
    nm: Naming,
    type_name: str,
    layout: tuple[sg.Signal, ...],
    name: str,
    const: bool,
    doc: str = "",
) -> CArg:
    """Struct argument bound field by field to a signal layout."""
    q = "const " if const else ""
    return CArg(
        f"{q}{nm.t(type_name)} *{name}",
        name,
        [f"{name}->{s.name}" for s in layout],
        doc,
        nm.t(type_name),
    )


def array_arg(nm: Naming, name: str, size: str, n: int, const: bool, doc: str = "") -> CArg:
    """Plain real array argument of ``n`` values, declared with its size macro ``<P>_<size>``."""
    q = "const " if const else ""
    macro = f"{nm.P}_{size}"
    return CArg(
        f"{q}{nm.real} {name}[{macro}]",
        name,
        [f"{name}[{i}]" for i in range(n)],
        doc,
        f"[{macro}]",
    )


def scalar_in(nm: Naming, name: str, doc: str = "") -> CArg:
    """Real scalar passed by value."""
    return CArg(f"{nm.real} {name}", name, [name], doc)


def scalar_out(nm: Naming, name: str, doc: str = "") -> CArg:
    """Real scalar returned through a pointer."""
    return CArg(f"{nm.real} *{name}", name, [f"*{name}"], doc)


def c_signature(ret: str, name: str, decls: list[str]) -> str:
    """A C prototype, wrapped at :data:`C_COLUMNS` with continuation lines under the ``(``.

    One column is kept free after the ``)``: the header appends ``;``, so the definition in
    the ``.c`` file and the declaration in the header are the same text.

    Parameters
    ----------
    ret, name : str
        Return type and function name.
    decls : list of str
        Parameter declarations, in order.

    Returns
    -------
    str
        One line, or several: a break after a ``,`` wherever the next declaration would not fit.
    """
    width = C_COLUMNS - 1
    head = f"{ret}{'' if ret.endswith('*') else ' '}{name}("  # "const char *name("
    pieces = [d + ("," if i < len(decls) - 1 else ")") for i, d in enumerate(decls)] or [")"]
    if len(head) + len(" ".join(pieces)) <= width:
        return head + " ".join(pieces)
    indent = " " * len(head)
    if len(indent) + max(len(x) for x in pieces) > width:
        indent = " " * 4
    lines, cur = [], head + pieces[0]
    for x in pieces[1:]:
        if len(cur) + 1 + len(x) > width:
            lines.append(cur)
            cur = indent + x
        else:
            cur = f"{cur} {x}"
    lines.append(cur)
    return "\n".join(lines)


def wrap_comment(text: str, lead: str = " * ", width: int = C_COLUMNS) -> list[str]:
    """``text`` as comment lines starting with ``lead``, each at most ``width`` columns."""
    words, lines, cur = text.split(), [], ""
    for w in words:
        if cur and len(lead) + len(cur) + 1 + len(w) > width:
            lines.append(lead + cur)
            cur = w
        else:
            cur = f"{cur} {w}" if cur else w
    if cur:
        lines.append(lead + cur)
    return lines


def doc_block(doc: str, args: list[tuple[str, CArg]], source: str = "") -> tuple[str, ...]:
    """Doxygen comment of a C function: its doc, one ``@param`` per argument, its model source.

    Parameters
    ----------
    doc : str
        What the function does.
    args : list of (direction, CArg)
        ``"in"``, ``"out"`` or ``"in,out"`` and the argument, in signature order.
    source : str
        The model function it is generated from (``module.function``), if any.

    Returns
    -------
    tuple of str
        Comment lines, ``/**`` to `` */``, none longer than :data:`C_COLUMNS`.
    """
    lines = ["/**", *wrap_comment(doc), " *"]
    for direction, a in args:
        text = f"@param[{direction}] {a.name} {a.shape}: {a.doc or a.name}"
        lines += wrap_comment(text, " * ")
        # continuation lines of one @param are indented under its text
        first = len(lines) - len(wrap_comment(text, " * "))
        for j in range(first + 1, len(lines)):
            lines[j] = " *     " + lines[j][3:]
    if source:
        lines += [" *", *wrap_comment(f"Generated from {source}.")]
    lines.append(" */")
    return tuple(_rewrap(line) for line in lines)


def _rewrap(line: str) -> str:
    """A comment line that overshot :data:`C_COLUMNS` through indentation, cut at the limit."""
    return line if len(line) <= C_COLUMNS else line[:C_COLUMNS]


def directions(spec_inputs: list[CArg], spec_outputs: list[CArg]) -> list[tuple[str, CArg]]:
    """``(direction, arg)`` for the declared arguments; an output aliasing an input is in,out."""
    seen: dict[str, str] = {}
    order: list[CArg] = []
    for d, args in (("in", spec_inputs), ("out", spec_outputs)):
        for a in args:
            if not a.decl:
                continue
            if a.name in seen:
                seen[a.name] = "in,out"
                continue
            seen[a.name] = d
            order.append(a)
    return [(seen[a.name], a) for a in order]


def emit_kernel(spec: KernelSpec, nm: Naming) -> EmittedKernel:
    """Print one kernel through :func:`pamgen.codegen.printer.print_kernel`.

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
    n_tr = len(spec.trace)
    # through the disk cache, keyed on everything the statements depend on
    printed: PrintedKernel = print_cached(
        spec.fn,
        [a.bindings for a in spec.inputs],
        [[""]] * n_tr + [a.bindings for a in spec.outputs],
        nm.P,
        nm.real,
        {o + n_tr: i for o, i in (spec.inplace or {}).items()},
        trace=spec.trace,
        guard_regions=spec.guard_regions,
    )
    args = spec.inputs + spec.outputs
    # an argument without a declaration is bound through another one's pointer (the derived
    # constants live in the gains struct): no parameter of its own
    # (a pointer read through such a binding is used, whether or not its own input is)
    bound = {a.name for i, a in enumerate(spec.inputs) if not a.decl and i in printed.used_inputs}
    unused = [
        a.name
        for i, a in enumerate(spec.inputs)
        if i not in printed.used_inputs and a.decl and a.name not in bound
    ]
    sig = c_signature("void", f"{nm.p}_{spec.c_name}", [a.decl for a in args if a.decl])
    source = f"{spec.source} ({printed.n_ops} operations)" if spec.source else ""
    docs = doc_block(spec.doc, directions(spec.inputs, spec.outputs), source)
    return EmittedKernel(
        spec.c_name, spec.doc, sig, unused, printed.lines, printed.n_ops, docs, spec.source
    )


@dataclass(frozen=True)
class RuntimeFn:
    """A hand-written runtime function (``codegen/runtime/``): its prototype and documentation.

    The one source of its signature: the header prints :attr:`signature`, and generation
    checks that the runtime C file defines the function with exactly this signature.
    """

    c_name: str
    ret: str
    args: list[tuple[str, CArg]]
    doc: str
    returns: str = ""

    def signature(self, nm: Naming) -> str:
        """The prototype with prefix ``nm`` (wrapped at :data:`C_COLUMNS`)."""
        return c_signature(self.ret, f"{nm.p}_{self.c_name}", [a.decl for _, a in self.args])

    def doc_lines(self) -> tuple[str, ...]:
        """The Doxygen block of the function."""
        lines = list(doc_block(self.doc, self.args))
        if self.returns:
            lines[-1:] = wrap_comment(f"@return {self.returns}") + [" */"]
        return tuple(lines)
