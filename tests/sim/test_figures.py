"""The figures: resolution, aligned shared axes, distinguishable series, the control input, titles
inside the figure, and image names that match what the commands write."""

from __future__ import annotations

import re
from functools import cache

import numpy as np
import pytest
from PIL import Image

from pamgen.identify import report
from pamgen.sim.scenario import load_scenario
from pamgen.sim.simulate import run_c
from tests.support.sil_support import ROOT

MIN_DPI = 150
#: the identification of the example data is shared with tests/identify/test_identify.py
pytestmark = pytest.mark.xdist_group("identification")


@cache
def _fig5():
    return run_c(load_scenario("fig5"))


def _capture(monkeypatch, module, name):
    """Replace a module's save step: keep the figure (laid out) instead of writing it."""
    figs = []

    def keep(fig, *args, **kwargs):
        fig.canvas.draw()  # runs the constrained layout
        figs.append(fig)

    monkeypatch.setattr(module, name, keep)
    return figs


def _dpi(path):
    return Image.open(path).info["dpi"][0]


def _title_inside(fig):
    r = fig.canvas.get_renderer()
    box, frame = fig._suptitle.get_window_extent(r), fig.bbox
    return box.x0 >= frame.x0 and box.x1 <= frame.x1 and box.y1 <= frame.y1


def test_tracking_plot_panels_and_resolution(tmp_path):
    from pamgen.sim.plots import plot_tracking

    path = tmp_path / "fig5.png"
    plot_tracking(_fig5(), path, "fig5", 101325.0)
    assert _dpi(path) >= MIN_DPI - 0.5


def test_tracking_plot_layout(monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    from pamgen.sim import plots as sim_plots

    figs = []

    def keep(fig, ax, plt, path, dpi):
        fig.canvas.draw()
        figs.append((fig, ax, dpi))

    monkeypatch.setattr(sim_plots, "_finish", keep)
    title = "fig5_mismatch: " + load_scenario("fig5_mismatch").description  # the longest
    sim_plots.plot_tracking(_fig5(), None, title, 101325.0)
    fig, ax, dpi = figs[0]
    labels = [a.get_ylabel() for a in ax]
    assert "µm" in labels[1], labels  # the error is drawn in micrometres
    assert any("valve" in lab for lab in labels), labels  # the control input
    err = ax[1].get_lines()[0].get_ydata()
    want = (_fig5().col("z_m") - _fig5().col("z_ref_m")) * 1e6
    np.testing.assert_allclose(err, want)
    x0 = {round(a.get_position().x0, 6) for a in ax}
    x1 = {round(a.get_position().x1, 6) for a in ax}
    assert len(x0) == 1 and len(x1) == 1, "panels not aligned"
    assert _title_inside(fig), "title cut off"
    assert dpi >= MIN_DPI


def test_error_axis_in_mm_beyond_a_millimetre():
    from pamgen.sim.plots import error_unit

    assert error_unit(np.array([0.0, 2e-6, -9e-4])) == (1e6, "µm")
    assert error_unit(np.array([0.0, -15e-3, np.nan])) == (1e3, "mm")  # a diverged plant


def test_disturbance_plot_shows_both_control_inputs(monkeypatch):
    """fig6: each run's valve voltage in its own panel (per sample and a moving mean), the runs
    named by what is off, and the estimate against the true disturbance."""
    from pamgen.sim import plots as sim_plots

    figs = []
    monkeypatch.setattr(sim_plots, "_finish", lambda fig, ax, plt, path, dpi: figs.append(ax))
    res = _fig5()
    sim_plots.plot_disturbance(res, res, None, "fig6", true_dis_N=-98.1)
    ax = figs[0]
    for a, run in ((ax[3], "off"), (ax[4], "on")):
        assert "valve" in a.get_ylabel() and f"loop {run}" in a.get_ylabel()
        raw, mean = a.get_lines()
        np.testing.assert_allclose(raw.get_ydata(), res.col("valve_V"))
        assert np.std(np.diff(mean.get_ydata())) < 0.2 * np.std(np.diff(raw.get_ydata()))
    labels = [t.get_text() for a in ax[:2] for t in a.get_legend().get_texts()]
    assert any("outer loop off" in t for t in labels) and any("outer loop on" in t for t in labels)
    true = [ln for ln in ax[2].get_lines() if set(ln.get_ydata()) == {-98.1}]
    assert true and "true -98.1 N" in [t.get_text() for t in ax[2].get_legend().get_texts()]


def test_moving_mean_is_a_centred_mean():
    from pamgen.sim.plots import moving_mean

    t = np.arange(100) * 1e-3
    x = np.random.default_rng(4).normal(size=100)
    m = moving_mean(t, x, 0.005)  # 5 samples
    np.testing.assert_allclose(m[10], np.mean(x[8:13]))
    np.testing.assert_allclose(m[0], np.mean(x[0:3]))  # shorter at the ends


def test_fig6_true_disturbance_is_the_load_step_weight():
    from pamgen.sim.simulate_scenario import _true_disturbance_N

    sc = load_scenario("fig6")
    m0 = sc.controller_params().load.mass_kg
    g = sc.truth_params().load.gravity_m_per_s2
    assert _true_disturbance_N(sc, sc.truth_params()) == pytest.approx(
        -(sc.truth["mass_step_kg"] - m0) * g
    )
    assert _true_disturbance_N(sc, sc.truth_params()) == pytest.approx(-98.1, abs=0.05)
    assert _true_disturbance_N(load_scenario("fig5"), sc.truth_params()) is None


@pytest.fixture(scope="module")
def ident():
    from tests.identify.test_identify import identified

    return identified()


def test_area_colour_bar_keeps_the_shared_axes_aligned(monkeypatch, ident, tmp_path):
    figs = _capture(monkeypatch, report, "_save")
    report._plot_area(ident, tmp_path / "area.png")
    fig = figs[0]
    top, bottom = fig.axes[0], fig.axes[1]
    assert top.get_position().x0 == pytest.approx(bottom.get_position().x0, abs=1e-6)
    assert top.get_position().x1 == pytest.approx(bottom.get_position().x1, abs=1e-6)
    assert len(fig.axes) == 3  # two panels and the colour bar


def test_valve_series_have_distinct_colours(monkeypatch, ident, tmp_path):
    figs = _capture(monkeypatch, report, "_save")
    report._plot_valve(ident, tmp_path / "valve.png")
    ax = figs[0].axes[0]
    fits = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-"]
    assert len(fits) == len(ident.valve.runs) > 10
    import matplotlib.colors as mc

    colours = {tuple(np.round(mc.to_rgba(ln.get_color()), 4)) for ln in fits}
    assert len(colours) == len({r.U_V for r in ident.valve.runs})


def test_doc_images_exist_and_are_named_as_simulate_writes_them():
    """Every docs/img/*.png a page shows is there, and is named as `pamgen simulate` (or
    robustness, analyze) names it."""
    from pamgen.sim.analysis.report import PLOT_NAMES

    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    shown = set()
    for page in pages:
        shown |= set(re.findall(r"docs/img/([\w.-]+\.png)|img/([\w.-]+\.png)", page.read_text()))
    names = {a or b for a, b in shown}
    assert names, "no figure referenced"
    simulate_names = set()
    for toml in (ROOT / "scenarios").glob("*.toml"):
        sc = load_scenario(toml.stem)
        simulate_names |= {f"{sc.name}.png", f"{sc.name}_disturbance.png"}
        # `pamgen robustness SC` writes histogram.png; the docs keep it as robustness_SC.png
        simulate_names.add(f"robustness_{sc.name}.png")
    # `pamgen analyze` writes bode.png, ...; the docs keep them as analyze_bode.png, ...
    simulate_names |= {f"analyze_{n}" for n in PLOT_NAMES}
    # docs/architecture.md: `python -m tools.import_graph --picture docs/img/architecture.png`
    simulate_names.add("architecture.png")
    for name in names:
        assert (ROOT / "docs" / "img" / name).is_file(), name
        assert name in simulate_names, f"docs/img/{name} is not a name pamgen simulate writes"
    for img in (ROOT / "docs" / "img").glob("*.png"):
        assert img.name in names, f"docs/img/{img.name} is shown nowhere"
        assert _dpi(img) >= MIN_DPI - 0.5, img.name
