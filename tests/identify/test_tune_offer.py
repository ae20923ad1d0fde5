"""``pamgen reidentify`` offers ``tune`` when the identified rig breaks the margin bounds.

The base file carries the paper's hand-picked poles (phase margin 29.5 deg on the reference rig):
the identified rig inherits them and breaks the 30 deg bound.  reidentify still generates (the
bounds warned about), and its summary and its warning name ``pamgen tune`` with the margins it
reaches, which hold the bounds.
"""

from __future__ import annotations

import pytest

from pamgen.core.resources import example_data_dir
from pamgen.identify.reidentify import reidentify
from pamgen.model.param_write import dump_params
from tests.support.sil_support import reference_params

pytestmark = pytest.mark.xdist_group("identification")


def test_reidentify_names_tune_and_its_margins_when_a_bound_breaks(tmp_path, capsys):
    base = tmp_path / "paper_poles.toml"
    base.write_text(
        dump_params(
            reference_params().replace(
                controller__observer_poles_per_s=(-80.0, -100.0),
                controller__velocity_observer_pole_per_s=-300.0,
            )
        )
    )
    res = reidentify(example_data_dir(), tmp_path / "out", base)
    assert res.margins["bounds_broken"], "the paper's poles should break the phase bound"
    assert (tmp_path / "out" / "generated" / "pam_controller.c").is_file()
    offer = res.tune_offer
    assert offer is not None and "error" not in offer, offer
    assert offer["phase_margin_deg"] >= 30.0 and offer["gain_margin_dB"] >= 6.0
    text = (tmp_path / "out" / "summary.md").read_text()
    assert "**Warning:**" in text and "`pamgen tune " in text
    assert f"reaches a phase margin of {offer['phase_margin_deg']:.1f} deg" in text
    err = capsys.readouterr().err
    assert "loop margins break the bounds" in err and "pamgen tune" in err
    assert "reaches a phase margin" in err
    assert [s for s, _ in res.stages][-1] == "tune (a bound is broken)"
