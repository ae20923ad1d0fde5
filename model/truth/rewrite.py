"""Rewrites of the truth plant's SX step that shorten its dependency chains (same values).

:func:`reciprocal_divisions`: every division ``a / b`` whose divisor ``b`` depends only on
inputs that stay fixed from call to call (the parameters, the mass, the spool time constant)
and whose dividend does not becomes ``a * (1 / b)``.  The rewrite is the controller's
(:mod:`pamgen.model.casadi_graph`, named here for the truth plant); the reciprocal is then
parameter-only work, which the C emitter hoists into the derived constants
(``pamgen.codegen.hoist``), so the step multiplies where it divided.  The value differs from
the division by at most one rounding of the reciprocal (relative 1.1e-16 per rewritten
operation); what changes is the time: on the host a double division has a latency of about
13-20 cycles against 3-4 for a multiplication, and the rewritten ones (``p / p_s`` before the
Saint-Venant root, ``log(r) / gamma``, ``zdot / v_tanh`` before the friction, ``F / m``) lie
on the chain from one Runge-Kutta stage to the next.
"""

from __future__ import annotations

from pamgen.model.casadi_graph import reciprocal, reciprocal_divisions

__all__ = ["reciprocal", "reciprocal_divisions"]
