"""Rules of the ``[table]`` section: size of the inverse valve table."""

from __future__ import annotations

from typing import Any

from pamgen.model.param_rules.base import _rule


@_rule("table.pressure_points", "must lie in [4, 257]")
def _rows(p: Any) -> str | None:
    n = p.table.pressure_points
    return None if 4 <= n <= 257 else f"got {n}"


@_rule("table.flow_points", "must be odd (zero flow on the grid) and lie in [5, 257]")
def _cols(p: Any) -> str | None:
    n = p.table.flow_points
    return None if 5 <= n <= 257 and n % 2 == 1 else f"got {n}"
