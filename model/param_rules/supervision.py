"""Rules of the ``[supervision]`` section: the sensor supervision and its safe reaction.

The detectors and their thresholds are :mod:`pamgen.model.supervision`; docs/supervision.md
derives each threshold.  The rules keep every value where the derivation holds: switches are 0
or 1, the persistence times span at least one sample and at most a second (a longer bridge is a
drive on a prediction, not a bridge), the allowances are fractions and rates a real valve and
muscle have, the false-alarm rate is a rate of a rare event.
"""

from __future__ import annotations

from typing import Any

from pamgen.model.param_rules.base import WARNING, _fmt, _range_rule, _rule

_range_rule(
    "supervision.reaction",
    0.0,
    1.0,
    "1",
    "0 (controlled stop, then hold) or 1 (hold at the safe voltage, brake request)",
)


@_rule("supervision.reaction", "must be 0 or 1")
def _reaction_switch(p: Any) -> str | None:
    x = p.supervision.reaction
    return None if x in (0.0, 1.0) else f"got {_fmt(x)}"


@_rule("supervision.latch", "must be 0 or 1 (1: a persistent fault latches until acknowledged)")
def _latch_switch(p: Any) -> str | None:
    x = p.supervision.latch
    return None if x in (0.0, 1.0) else f"got {_fmt(x)}"


_range_rule(
    "supervision.stop_deceleration_m_per_s2",
    0.01,
    20.0,
    "m/s^2",
    "a controlled stop: slower than 0.01 m/s^2 never ends within the stroke, faster than 2 g "
    "is a crash",
    lo_open=False,
)


def _bridge_rule(key: str, what: str) -> None:
    """A persistence time: at least one sample period, at most 1 s."""
    name = key.split(".")[1]

    @_rule(key, f"must span at least one sample period and at most 1 s (a longer bridge {what})")
    def check(p: Any) -> str | None:
        x, ts = getattr(p.supervision, name), p.controller.sample_period_s
        return None if ts <= x <= 1.0 else f"got {_fmt(x)} s with Ts = {_fmt(ts)} s"


_bridge_rule("supervision.pressure_bridge_s", "drives the valve on the prediction alone")
_bridge_rule("supervision.encoder_bridge_s", "tracks on dead reckoning alone")


_range_rule(
    "supervision.flow_uncertainty",
    0.0,
    0.9,
    "1",
    "a relative error of the modelled pressure rate; at 0.9 or more the residual detects no "
    "stuck sensor (it allows for a reading that hardly moves)",
)
_range_rule(
    "supervision.pressure_drift_Pa_per_s",
    0.0,
    1.0e6,
    "Pa/s",
    "a pressure rate the model may miss: 10 bar/s or more is a valve, not a leak (Pa/s?)",
)
_range_rule(
    "supervision.pressure_lag_s",
    0.0,
    0.1,
    "s",
    "an unmodelled lag of spool, sensor and delay: 0.1 s or more is no fast pneumatic loop",
)
_range_rule(
    "supervision.false_alarm_interval_s",
    3600.0,
    1.0e13,
    "s",
    "a mean time between false alarms: less than an hour is an alarm that is ignored, beyond "
    "3e5 years the threshold no longer follows the Gaussian tail",
)
_range_rule(
    "supervision.jerk_uncertainty_m_per_s3",
    1.0,
    1.0e5,
    "m/s^3",
    "the trolley's jerk the reference does not hold: below 1 m/s^3 every start of a move "
    "trips the encoder gate, 1e5 m/s^3 would let any spike through",
)
_range_rule(
    "supervision.hold_band",
    0.01,
    1.0,
    "1",
    "a fraction of the weight: below 1 % no identified model starts, at 100 % any pressure "
    "above ambient passes",
)


@_rule(
    "supervision.pressure_bridge_s",
    "should be at most 0.04 s: a stuck reading is then detected within 50 ms of a 10 kPa offset",
    WARNING,
)
def _p_bridge_fast(p: Any) -> str | None:
    x = p.supervision.pressure_bridge_s
    return None if x <= 0.04 else f"got {_fmt(x)} s"


@_rule(
    "supervision.stop_deceleration_m_per_s2",
    "should be below the deceleration the plausibility bounds allow (model.envelope): the "
    "stop must be one the muscle can make",
    WARNING,
)
def _stop_feasible(p: Any) -> str | None:
    a = p.supervision.stop_deceleration_m_per_s2
    g = p.load.gravity_m_per_s2
    return None if a <= g else f"got {_fmt(a)} m/s^2 > g = {_fmt(g)} m/s^2"
