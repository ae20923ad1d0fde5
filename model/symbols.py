"""Symbolic views of the parameter set, built from :func:`pamgen.model.parameters.runtime_fields`.

A *view* gives attribute access ``view.load.mass_kg`` or ``view.muscle.area_coeffs[2]`` to
whatever stands behind each parameter: a CasADi ``SX`` element (for the code-generated graphs),
a SymPy symbol (for the analytic derivations) or a float (for numeric evaluation).  Because all
three come from the same field list, the math and the generated C struct cannot drift apart.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

from pamgen.model.parameters import RigParams, ScalarField, flatten, runtime_fields

if TYPE_CHECKING:  # CasADi and SymPy are imported where a view of their symbols is built
    import casadi as ca
    import sympy as sp


def build_view(items: Sequence[Any], fields: Sequence[ScalarField] | None = None) -> Any:
    """Arrange one item per scalar field into a ``view.section.key`` namespace.

    Parameters
    ----------
    items : sequence
        One entry per field of :func:`pamgen.model.parameters.runtime_fields`, same order.
    fields : sequence of ScalarField, optional
        The field list; defaults to :func:`runtime_fields`.

    Returns
    -------
    types.SimpleNamespace
        Sections as attributes; vector parameters become lists.
    """
    fields = list(fields or runtime_fields())
    if len(items) != len(fields):
        raise ValueError(f"expected {len(fields)} items, got {len(items)}")
    sections: dict[str, dict[str, Any]] = {}
    for sf, item in zip(fields, items, strict=True):
        sec = sections.setdefault(sf.section, {})
        if sf.index is None:
            sec[sf.key] = item
        else:
            sec.setdefault(sf.key, []).append(item)
    return SimpleNamespace(**{k: SimpleNamespace(**v) for k, v in sections.items()})


def casadi_param_vector() -> tuple[ca.SX, Any]:
    """CasADi symbol vector of all runtime parameters and its view.

    Returns
    -------
    vector : casadi.SX
        Column of symbols, one per scalar field.
    view : SimpleNamespace
        ``view.section.key`` access to the same symbols.
    """
    # deferred: importing it at the top would load NumPy, CasADi with this module
    import casadi as ca

    fields = runtime_fields()
    vec = ca.SX.sym("prm", len(fields))
    return vec, build_view([vec[i] for i in range(len(fields))], fields)


def sympy_param_view() -> Any:
    """SymPy symbols for every runtime parameter, named after the C field.

    Returns
    -------
    SimpleNamespace
        ``view.section.key`` access; symbols are real.
    """
    # deferred: importing it at the top would load SymPy with this module
    import sympy as sp

    fields = runtime_fields()
    return build_view(
        [sp.Symbol(sf.c_ref.replace("[", "_").rstrip("]"), real=True) for sf in fields], fields
    )


def numeric_view(params: RigParams) -> Any:
    """Float view of a parameter set (same shape as the symbolic views).

    Parameters
    ----------
    params : RigParams
        The parameter set.

    Returns
    -------
    SimpleNamespace
        ``view.section.key`` access to floats.
    """
    view = build_view(flatten(params))
    return with_constants(view, params)


def with_constants(view: Any, params: RigParams) -> Any:
    """Attach the generation-time constants a view's equations need (``valve.flow_law``).

    The integer parameters are not in the runtime vector (:func:`runtime_fields`); the valve's
    orifice law selects which equation is built (:mod:`pamgen.model.valve_flow`).

    Parameters
    ----------
    view : SimpleNamespace
        A view from :func:`build_view` (symbolic or numeric).
    params : RigParams
        Where the constants come from.

    Returns
    -------
    SimpleNamespace
        The same view (modified in place).
    """
    view.valve.flow_law = int(params.valve.flow_law)
    return view


#: runtime parameters a build may fix at generation time: ``name -> (section, field)``
SPECIALISABLE = {
    "muscle.hysteresis_fraction": ("muscle", "hysteresis_fraction"),
    "gas.heat_capacity_ratio": ("gas", "heat_capacity_ratio"),
}


def specialise(view: Any, params: RigParams) -> Any:
    """Fix, at generation time, what the law of these parameters does not need at run time.

    * ``muscle.hysteresis_fraction`` = 0 (no hysteresis, as on the reference rig): the view's
      field becomes the constant 0.0, so the direction state's update (an exponential) and
      every hysteresis term drop out of the kernels;
    * ``gas.heat_capacity_ratio`` (with the Saint-Venant law): the valve's flow limits use the
      flow function fitted for it (:func:`pamgen.model.valve_flow.flow_shape_fit`).

    ``view.specialised`` lists ``(name, runtime symbol, value)``: ``pam_ctrl_init`` refuses a
    parameter set that contradicts one (start bit ``PARAMS``).  Views without it (numeric
    ones) are general.

    Parameters
    ----------
    view : SimpleNamespace
        A symbolic view from :func:`build_view` (modified in place).
    params : RigParams
        The parameter set the build is generated for.

    Returns
    -------
    SimpleNamespace
        The same view.
    """
    spec = []
    alpha = float(params.muscle.hysteresis_fraction)
    if alpha == 0.0:
        spec.append(("muscle.hysteresis_fraction", view.muscle.hysteresis_fraction, 0.0))
        view.muscle.hysteresis_fraction = 0.0
    if int(params.valve.flow_law) == 0:
        eta = float(params.gas.heat_capacity_ratio)
        spec.append(("gas.heat_capacity_ratio", view.gas.heat_capacity_ratio, eta))
        view.flow_shape_eta = eta
    view.specialised = tuple(spec)
    return view


def specialised_names(params: RigParams) -> tuple[str, ...]:
    """The parameters a build generated for ``params`` is specialised to (:func:`specialise`).

    Parameters
    ----------
    params : RigParams
        The parameter set the build is generated for.

    Returns
    -------
    tuple of str
        Their dotted names (``muscle.hysteresis_fraction``, ...), in :func:`specialise`'s order.
    """
    return tuple(name for name, _, _ in specialise(numeric_view(params), params).specialised)


def sympy_to_casadi(expr: sp.Expr, symbols: Sequence[sp.Symbol], values: Sequence[ca.SX]) -> ca.SX:
    """Translate a SymPy expression into a CasADi expression by substituting symbols.

    Parameters
    ----------
    expr : sympy.Expr
        Expression in ``symbols``.
    symbols : sequence of sympy.Symbol
        Free symbols of ``expr``.
    values : sequence of casadi.SX
        What each symbol becomes.

    Returns
    -------
    casadi.SX
        The same expression built from CasADi operations.
    """
    # deferred: importing it at the top would load NumPy, CasADi with this module
    import casadi as ca

    # deferred: importing it at the top would load SymPy with this module
    import sympy as sp

    mapping: dict[str, Callable[..., Any]] = {
        "exp": ca.exp,
        "expm1": ca.expm1,
        "sinh": ca.sinh,
        "cosh": ca.cosh,
        "sqrt": ca.sqrt,
        "Abs": ca.fabs,
        "log": ca.log,
        "tanh": ca.tanh,
    }
    fn = sp.lambdify(list(symbols), expr, modules=[mapping, "math"])
    return fn(*values)
