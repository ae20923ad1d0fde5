"""Rules of every real value: representable in single precision (the float build of the C code).

The generated C compiles for ``double`` and, with ``-D<PREFIX>_USE_FLOAT``, for ``float``; both
builds are offered for every parameter file, so every real parameter must be exactly what the
float build can hold without silently changing it: zero, or a *normal* single-precision number
(``FLT_MIN <= |x| <= FLT_MAX``).  A smaller non-zero value would be flushed to zero or become a
subnormal (a literal of ``1e-300`` is ``0.0F``); a larger one does not compile under ``-Werror``
("floating constant exceeds range") or overflows to infinity at run time.

The rule is *secondary*: it is reported only when no other error names the key, because the
plausible-magnitude rules of the sections already exclude most such values with a better reason.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pamgen.model.param_rules.base import ERROR, RULES, Rule, _fmt
from pamgen.model.parameters import SECTIONS

#: smallest positive normal and largest finite single-precision numbers (IEEE 754 binary32)
FLT_MIN = float(np.finfo(np.float32).tiny)
FLT_MAX = float(np.finfo(np.float32).max)

TEXT = (
    f"must be 0 or a normal single-precision number, {FLT_MIN:.6g} <= |x| <= {FLT_MAX:.6g}: "
    "the float build would flush it to zero or overflow"
)


def float_normal(x: float) -> bool:
    """True when ``x`` is 0 or a finite, normal single-precision number.

    Parameters
    ----------
    x : float
        Value.

    Returns
    -------
    bool
        Whether a float build holds it unchanged in magnitude (up to rounding).
    """
    return x == 0.0 or FLT_MIN <= abs(x) <= FLT_MAX


def _register(sec: str, name: str) -> None:
    def check(p: Any) -> str | None:
        x = getattr(getattr(p, sec), name)
        if not isinstance(x, tuple):
            return None if float_normal(x) else f"got {_fmt(x)}"
        bad = [f"[{i}] = {_fmt(v)}" for i, v in enumerate(x) if not float_normal(v)]
        return None if not bad else "got " + ", ".join(bad)

    RULES.append(Rule(f"{sec}.{name}", TEXT, ERROR, check, secondary=True))


for _sec, _cls in SECTIONS.items():
    for _f in _cls.__dataclass_fields__.values():
        if not _f.metadata["integer"]:
            _register(_sec, _f.name)
