"""Rules of the ``[sensors]`` section: encoder resolution and pressure-sensor noise.

Both set margins of the controller's plausibility checks (:mod:`pamgen.model.controller_step`):
a position sample may deviate from the prediction by two counts beyond what the rig's
acceleration allows, a pressure sample by six standard deviations beyond what the valve's flow
allows.
"""

from __future__ import annotations

from typing import Any

from pamgen.model.param_rules.base import WARNING, _fmt, _magnitude_rule, _rule, _sign_rule

_sign_rule("sensors.encoder_resolution_m", "must be > 0", lambda x: x > 0)
_magnitude_rule(
    "sensors.encoder_resolution_m",
    1.0e-9,
    0.01,
    "m",
    "a position encoder's count, from 1 nm (interferometer) to 10 mm (a larger number is um "
    "or mm, not m)",
)
_sign_rule("sensors.pressure_noise_Pa", "must be >= 0", lambda x: x >= 0)
_magnitude_rule(
    "sensors.pressure_noise_Pa",
    0.0,
    1.0e5,
    "Pa",
    "a pressure sensor's noise: 1 bar of noise is no sensor (mbar or kPa for Pa?)",
    applies=lambda x: x >= 0,
)


@_rule(
    "sensors.encoder_resolution_m",
    "should be below 1/100 of the operating range: a coarser encoder cannot resolve the moves",
    WARNING,
)
def _encoder_fine(p: Any) -> str | None:
    q = p.sensors.encoder_resolution_m
    stroke = p.controller.z_max_m - p.controller.z_min_m
    return None if q * 100.0 <= stroke else f"got {_fmt(q)} m for a {_fmt(stroke)} m range"


@_rule(
    "sensors.pressure_noise_Pa",
    "should be below 1/20 of the pressure range [pressure_min_Pa, pressure_max_Pa]",
    WARNING,
)
def _pressure_quiet(p: Any) -> str | None:
    s = p.sensors.pressure_noise_Pa
    span = p.controller.pressure_max_Pa - p.controller.pressure_min_Pa
    return None if s * 20.0 <= span else f"got {_fmt(s)} Pa for a {_fmt(span)} Pa range"


_magnitude_rule(
    "sensors.pressure_offset_Pa",
    0.0,
    1.0e5,
    "Pa",
    "a pressure sensor's zero offset: an offset of 1 bar or more is no calibrated sensor "
    "(kPa or mbar for Pa?)",
    applies=lambda x: True,
    absolute=True,
)


@_rule(
    "sensors.pressure_offset_Pa",
    "should be below 1/10 of the pressure range [pressure_min_Pa, pressure_max_Pa]",
    WARNING,
)
def _offset_small(p: Any) -> str | None:
    d = abs(p.sensors.pressure_offset_Pa)
    span = p.controller.pressure_max_Pa - p.controller.pressure_min_Pa
    return None if d * 10.0 <= span else f"got {_fmt(d)} Pa for a {_fmt(span)} Pa range"


_sign_rule(
    "sensors.pressure_resolution_Pa", "must be >= 0 (0: a continuous reading)", lambda x: x >= 0
)
_magnitude_rule(
    "sensors.pressure_resolution_Pa",
    0.0,
    1.0e5,
    "Pa",
    "the step of a pressure reading: a 1 bar step is no sensor (mbar or kPa for Pa?)",
    applies=lambda x: x >= 0,
)
