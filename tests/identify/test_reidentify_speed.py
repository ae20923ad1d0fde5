"""What made ``pamgen reidentify`` faster keeps its results (issue 14).

* the SIL check's C side, called on rows of preallocated arrays, equals the per-call
  :class:`pamgen.codegen.cbuild.GeneratedController` methods (an independent path to the same C);
* the mapped reference ``init`` equals the per-point one.
"""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.model.parameters import flatten

N = 60


@pytest.fixture(scope="module")
def cc():
    from tests.support.sil_support import c_controller

    return c_controller("double")


@pytest.fixture(scope="module")
def rc():
    from tests.support.sil_support import reference_controller

    return reference_controller()


def _points(rc, seed):
    rng = np.random.default_rng(seed)
    c = rc.params.controller
    zd = rng.uniform(c.z_min_m, c.z_max_m, N)
    y = np.column_stack(
        [zd + rng.uniform(-1e-3, 1e-3, N), rng.uniform(c.pressure_min_Pa, c.pressure_max_Pa, N)]
    )
    r = np.column_stack(
        [zd, rng.uniform(-0.3, 0.3, N), rng.uniform(-2, 2, N), rng.uniform(-20, 20, N)]
    )
    return rng, y, r


def test_row_calls_equal_the_per_call_wrappers(cc, rc):
    from pamgen.identify.reidentify_checks import (
        _c_output_rows,
        _c_plant_rows,
        _c_update_rows,
    )

    rng, y, r = _points(rc, 11)
    prm, gains = np.asarray(flatten(rc.params), float), rc.gains
    # the law's part of the state: the update kernel's input
    st = np.array([rc.init_state(y[i], r[i])[: len(sg.STATE)] for i in range(N)])
    st += rng.normal(0, 1.0, st.shape) * (np.arange(len(sg.STATE)) < 3)
    rows = _c_update_rows(cc, prm, gains, st, y, r)
    for i in range(N):
        want = cc.update(prm, gains, st[i], y[i], r[i])
        for k, w in enumerate(want):
            np.testing.assert_array_equal(rows[k][i], np.atleast_1d(w))
    # the output's effective voltage (e_V), over and beyond the voltage range
    e, s, d, ud = (
        rng.uniform(-8, 8, N),
        rng.choice([0.0, 2.0, 64.0], N),
        rng.choice([0.0, 1.0], N),
        rng.uniform(-8, 8, N),
    )
    np.testing.assert_array_equal(
        _c_output_rows(cc, prm, gains, e, s, d, ud),
        [cc.output(prm, *x) for x in zip(e, s, d, ud, strict=True)],
    )
    x = np.column_stack(
        [rng.uniform(1.02e5, 8e5, N), rng.uniform(0.02, 0.3, N), rng.uniform(-0.5, 0.5, N)]
    )
    uu = rng.uniform(-5, 5, N)
    np.testing.assert_array_equal(
        _c_plant_rows(cc, prm, x, uu), [cc.plant(prm, x[i], uu[i]) for i in range(N)]
    )


def test_mapped_init_equals_the_per_point_init(rc):
    _, y, r = _points(rc, 12)
    mapped = np.asarray(
        rc.kernels.init.map(N)(rc.prm, rc.gains, y.T, r.T, np.zeros((1, N)))[0], float
    ).T
    n = len(sg.STATE)  # the law's init: the first part of the controller's
    np.testing.assert_array_equal(mapped, [rc.init_state(y[i], r[i])[:n] for i in range(N)])


# --------------------------------------------------------------------------- Worker
def _pid_and_double(x):
    import os

    return os.getpid(), x * 2


def _raise_key():
    raise KeyError("from the worker")


def _start_sleeper(path):
    """A task that forks a Background child which outlives the task (stopped with the worker)."""
    import time

    from pamgen.core.background import Background, stop_with_worker

    def sleep_then_write():
        time.sleep(1.0)
        path.write_text("not stopped")

    bg = stop_with_worker(Background(sleep_then_write))
    return bg.forked


_PREPARED = []


def _prepare():
    _PREPARED.append(True)


def _was_prepared():
    return bool(_PREPARED)


def test_worker_runs_tasks_in_order_and_raises_theirs(monkeypatch):
    import os

    from pamgen.core.background import DISABLE_ENV, Worker

    w = Worker(_prepare)
    data = np.arange(4.0)
    w.submit(_was_prepared)
    w.submit(_pid_and_double, data)
    w.submit(_raise_key)
    w.submit(_pid_and_double, 3)
    assert w.result() is True  # prepare ran first, in the child
    pid, doubled = w.result()
    np.testing.assert_array_equal(doubled, data * 2)
    assert (pid != os.getpid()) == w.forked
    with pytest.raises(KeyError, match="from the worker"):
        w.result()
    assert w.result()[1] == 6  # the worker goes on after a failed task
    w.close()
    assert not _PREPARED  # prepare never ran here
    monkeypatch.setenv(DISABLE_ENV, "1")
    inline = Worker(_prepare)
    inline.submit(_pid_and_double, 1)
    assert not inline.forked and inline.result() == (os.getpid(), 2) and _PREPARED


def test_worker_cancel_stops_its_tasks_children(tmp_path):
    import multiprocessing as mp
    import time

    from pamgen.core.background import Worker

    w = Worker(_prepare)
    flag = tmp_path / "flag"
    w.submit(_start_sleeper, flag)
    forked = w.result()
    t0 = time.perf_counter()
    w.cancel()
    assert time.perf_counter() - t0 < 2.0
    time.sleep(1.5 if forked else 0.0)
    assert not flag.exists()  # the grandchild was stopped with the worker
    assert not mp.active_children()


def _since_reversal_loop(z, v):
    """The definition, sample by sample: travel since the last change of direction."""
    s = np.sign(v)
    out = np.empty_like(z)
    z_ref = z[0]
    for k in range(z.size):
        if k and s[k] != s[k - 1] and s[k] != 0:
            z_ref = z[k]
        out[k] = abs(z[k] - z_ref)
    return out


def test_since_reversal_equals_the_sample_loop():
    from pamgen.identify.fit import since_reversal

    rng = np.random.default_rng(21)
    for n in (1, 2, 7, 300):
        z = np.cumsum(rng.normal(0, 1e-3, n))
        v = rng.choice([-1.0, 0.0, 1.0], n) * rng.uniform(0.5, 2.0, n)  # stops included
        np.testing.assert_array_equal(since_reversal(z, v), _since_reversal_loop(z, v))


# --------------------------------------------------------------------------- early report figures
def test_plant_fit_figures_drawn_early_are_not_drawn_again(tmp_path, monkeypatch):
    import dataclasses
    import pickle

    from pamgen.identify import report
    from pamgen.identify.pipeline import PlantFits
    from tests.identify.test_identify import identified

    ident = identified()
    fits = PlantFits(
        ident.area, ident.volume, ident.friction, ident.params.load.friction_tanh_velocity_m_per_s
    )
    fits = pickle.loads(pickle.dumps(fits))  # as the worker receives them: other objects
    early, late = tmp_path / "early", tmp_path / "late"
    drawn = report.plot_plant_fits(fits, early)
    names = ("area.png", "volume.png", "friction.png")
    report.plot_plant_fits(ident, late)
    for n in names:  # the same figures from the fits as from the identification
        assert (early / n).read_bytes() == (late / n).read_bytes(), n
    calls = []
    real = report.plot_plant_fits
    monkeypatch.setattr(report, "plot_plant_fits", lambda *a: calls.append(a) or real(*a))
    report.write_report(ident, early, drawn)
    assert not calls  # equal fits: not drawn again
    other = dataclasses.replace(
        drawn, friction_tanh_velocity_m_per_s=2.0 * ident.params.load.friction_tanh_velocity_m_per_s
    )
    report.write_report(ident, early, other)
    assert len(calls) == 1  # other fits: the identification's own are drawn
    for n in names:
        assert (early / n).read_bytes() == (late / n).read_bytes(), n


def test_identify_dir_hands_over_the_plant_fits_it_returns():
    from pamgen.identify import identify_dir
    from tests.identify.test_identify import DATA, base

    got = []
    ident = identify_dir(DATA, base(), on_plant_fits=got.append)
    (f,) = got
    assert f.area is ident.area and f.volume is ident.volume and f.friction is ident.friction
    assert f.friction_tanh_velocity_m_per_s == ident.params.load.friction_tanh_velocity_m_per_s
