"""The experiments' log, read back: a real log of the generated C on the independent plant,
then damaged, truncated, aborted and resumed; every case a named error or warning, and the
dataset's gaps exactly where the samples were lost."""

from __future__ import annotations

import struct
import warnings

import numpy as np
import pytest

from pamgen.cli.main import main
from pamgen.codegen.experiments import write_experiments
from pamgen.identify.exp_log import LogError, LogWarning, read_log
from pamgen.identify.exp_log_check import check_complete
from pamgen.identify.io import read_csv
from pamgen.identify.log2data import log_to_data
from pamgen.model import experiment_log as lg
from pamgen.sim.experiments_run import build_host, run_experiments
from pamgen.sim.rig.params import build_rig, read_rig_file
from tests.support.sil_support import BUILD, GENERATED, PARAMS_FILE

TINY = """
[valve]
fill_openings_V = [0.5, 2.0]
vent_openings_V = [0.5, 2.0]
run_time_s = 3.0
min_run_time_s = 1.0
settle_s = 0.2
[volume]
positions_m = [0.01, 0.11, 0.21, 0.315]
[area]
enabled = false
[friction]
enabled = false
"""


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """The tiny schedule built for the host; a function running it on the reference rig."""
    d = tmp_path_factory.mktemp("explog")
    (d / "tiny.toml").write_text(TINY, encoding="utf-8")
    write_experiments(PARAMS_FILE, d / "tiny.toml", d / "exp")
    exe = build_host(GENERATED, d / "exp")
    rig = build_rig(
        read_rig_file(PARAMS_FILE), {"spool_tau_s": 0.003, "encoder_resolution_m": 1e-6}
    )

    def run(name: str, **kw):
        res = run_experiments(exe, rig, d / f"{name}.bin", seed=3, **kw)
        return res

    return d, run


@pytest.fixture(scope="module")
def intact(sim):
    d, run = sim
    res = run("intact")
    assert res.returncode == 0, res.output
    return res.log


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, type, length) of every record of an intact log."""
    out, i = [], 0
    while i < len(data):
        _, code, n, _ = lg.HEADER.unpack_from(data, i)
        out.append((i, code, n))
        i += lg.OVERHEAD + n
    return out


def _quiet(fn, *a, **k):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        out = fn(*a, **k)
    return out, [str(x.message) for x in w]


def test_an_intact_log_is_a_complete_dataset(intact, tmp_path):
    log = read_log(intact)
    assert log.ended and log.aborted is None and not log.damaged_bytes and not log.lost_records
    assert check_complete(log) == []
    assert [r.run for r in log.runs if r.experiment == "valve"] == [1, 2, 3, 4, 5, 6, 7]
    assert all(r.complete and r.n_lost == 0 for r in log.runs)
    data, notes = _quiet(log_to_data, [intact], tmp_path / "data", PARAMS_FILE, date="2026-01-02")
    assert notes == [f"{intact}: no complete area run in the log: pamgen identify needs them"]
    valve = read_csv(tmp_path / "data" / "valve.csv", ("run", "t_s", "U_V", "p_Pa"), 10)
    assert sorted(set(valve["run"])) == [1, 2, 3, 4, 5, 6, 7]
    text = (tmp_path / "data" / "valve.csv").read_text()
    assert "# rig: params/reference_rig.toml" in text and "# date: 2026-01-02" in text
    assert "# schedule: SHA-256" in text and "valve: 7 runs into a 10 L vessel" in text
    assert data.rows["volume.csv"] == 8
    vol = read_csv(tmp_path / "data" / "volume.csv", ("z_m", "V_m3"), 8)
    # the plant's own V(z) (its b_i), not the model's: the clamped fills against the vessel
    b = read_rig_file(PARAMS_FILE)["muscle"]["volume_coeffs"]
    true = np.polynomial.polynomial.polyval(vol["z_m"], b)
    assert np.max(np.abs(vol["V_m3"] / true - 1.0)) < 2e-3


def test_a_damaged_byte_loses_one_sample_at_its_time(intact, tmp_path):
    raw = bytearray(intact.read_bytes())
    recs = _records(bytes(raw))
    samples = [r for r in recs if r[1] >= lg.SAMPLE_TYPE]
    off = samples[700][0] + 6  # inside the payload of one sample of valve run 1 or 2
    raw[off] ^= 0x40
    bad = tmp_path / "flip.bin"
    bad.write_bytes(bytes(raw))
    log = read_log(bad)
    assert log.damaged_bytes == 16 and log.lost_records == 1
    _, notes = _quiet(check_complete, log)
    assert any("16 damaged byte(s) skipped" in n and str(samples[700][0]) in n for n in notes)
    assert any("1 record(s) lost" in n for n in notes)
    lost = [r for r in log.runs if r.n_lost]
    assert len(lost) == 1 and lost[0].n_lost == 1
    good = next(
        r
        for r in read_log(intact).runs
        if r.run == lost[0].run and r.experiment == lost[0].experiment
    )
    a, b = lost[0].columns(log.period_s), good.columns(log.period_s)
    gap = np.flatnonzero(np.isnan(a["p_Pa"]))
    assert gap.size == 1
    np.testing.assert_array_equal(a["t_s"], b["t_s"])
    keep = ~np.isnan(a["p_Pa"])
    np.testing.assert_array_equal(a["p_Pa"][keep], b["p_Pa"][keep])


def test_more_than_256_lost_samples_keep_their_times(intact, tmp_path):
    raw = intact.read_bytes()
    recs = _records(raw)
    samples = [r for r in recs if r[1] >= lg.SAMPLE_TYPE]
    start, end = samples[100][0], samples[400][0]  # 300 consecutive samples cut out
    cut = tmp_path / "cut.bin"
    cut.write_bytes(raw[:start] + raw[end:])
    log = read_log(cut)
    assert log.lost_records == 300 and log.damaged_bytes == 0
    r = next(r for r in log.runs if r.n_lost)
    good = next(g for g in read_log(intact).runs if g.run == r.run and g.experiment == r.experiment)
    a, b = r.columns(log.period_s), good.columns(log.period_s)
    keep = ~np.isnan(a["p_Pa"])
    assert (~keep).sum() == 300
    np.testing.assert_array_equal(a["p_Pa"][keep], b["p_Pa"][keep])


def test_a_truncated_log_is_an_error_and_partial_uses_the_runs_before(intact, tmp_path):
    raw = intact.read_bytes()
    recs = _records(raw)
    begins = [r for r in recs if r[1] == lg.RECORDS["run_begin"][0]]
    at = begins[2][0] + 4000  # well into valve run 3
    short = tmp_path / "short.bin"
    short.write_bytes(raw[:at])
    log = read_log(short)
    with pytest.raises(LogError, match=r"truncated: the log ends in valve run 3 \(step \d+\)"):
        check_complete(log)
    data, notes = _quiet(log_to_data, [short], tmp_path / "d", PARAMS_FILE, partial=True)
    assert any("truncated" in n and "the completed runs are used" in n for n in notes)
    valve = read_csv(tmp_path / "d" / "valve.csv", ("run", "t_s"), 10)
    assert sorted(set(valve["run"])) == [1, 2]


def test_an_aborted_log_names_the_reason_and_a_resumed_session_completes_it(sim, tmp_path):
    d, run = sim
    res = run("aborted", abort_at_ask=2)  # the operator aborts when asked to reconnect
    assert res.returncode == 1 and "aborted: the operator aborted" in res.output
    log = read_log(res.log)
    with pytest.raises(
        LogError,
        match=r"aborted in step \d+ \(valve, run 0\): the operator "
        r"aborted.*--partial",
    ):
        check_complete(log)
    resumed = run("resumed", first_experiment=1)  # the volume experiment on
    assert resumed.returncode == 0
    data, notes = _quiet(
        log_to_data, [res.log, resumed.log], tmp_path / "d", PARAMS_FILE, partial=True
    )
    assert data.rows["volume.csv"] == 8 and data.rows["valve.csv"] > 1000
    assert any("aborted" in n for n in notes)


def test_a_record_sent_twice_is_read_once(intact, tmp_path):
    raw = intact.read_bytes()
    off, code, n = [r for r in _records(raw) if r[1] >= lg.SAMPLE_TYPE][500]
    rec = raw[off : off + lg.OVERHEAD + n]
    dup = tmp_path / "dup.bin"
    dup.write_bytes(raw[: off + len(rec)] + rec + raw[off + len(rec) :])
    log = read_log(dup)
    assert log.duplicates == 1 and log.lost_records == 0
    _, notes = _quiet(check_complete, log)
    assert notes == [f"{dup}: 1 record(s) sent twice: each read once"]
    assert [len(r.index) for r in log.runs] == [len(r.index) for r in read_log(intact).runs]


def test_sessions_in_one_file_are_a_resumed_session(sim, tmp_path):
    d, run = sim
    first = run("first", abort_at_ask=2)
    second = run("second", first_experiment=1)
    both = tmp_path / "both.bin"
    both.write_bytes(first.log.read_bytes() + second.log.read_bytes())
    log = read_log(both)
    assert len(log.sessions) == 2 and log.lost_records == 0 and log.damaged_bytes == 0
    data, _ = _quiet(log_to_data, [both], tmp_path / "d", PARAMS_FILE, partial=True)
    assert data.rows["volume.csv"] == 8


def test_foreign_and_mismatched_logs_are_refused(intact, tmp_path):
    junk = tmp_path / "junk.bin"
    junk.write_bytes(np.random.default_rng(1).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    with pytest.raises(LogError, match="holds no SESSION record"):
        read_log(junk)
    raw = intact.read_bytes()
    first = _records(raw)[1][0]
    headless = tmp_path / "headless.bin"
    headless.write_bytes(raw[first:])
    with pytest.raises(LogError, match="holds no SESSION record"):
        read_log(headless)
    other = tmp_path / "other.toml"
    other.write_text(PARAMS_FILE.read_text() + "\n# another file\n", encoding="utf-8")
    with pytest.raises(LogError, match="another parameter file"):
        log_to_data([intact], tmp_path / "d", other)
    assert not (tmp_path / "d").exists()


def test_strict_turns_gaps_into_errors_and_the_cli_exits_2(intact, tmp_path, capsys):
    raw = bytearray(intact.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    bad = tmp_path / "bad.bin"
    bad.write_bytes(bytes(raw))
    with pytest.raises(LogError, match="--strict: .*damaged byte"), warnings.catch_warnings():
        warnings.simplefilter("ignore", LogWarning)
        log_to_data([bad], tmp_path / "d", PARAMS_FILE, strict=True)
    assert not (tmp_path / "d").exists()
    rc = main(
        [
            "log2data",
            str(bad),
            "--out",
            str(tmp_path / "d"),
            "--params",
            str(PARAMS_FILE),
            "--strict",
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "error:" in err and "damaged byte" in err


def test_sample_records_are_the_stated_size():
    assert lg.SAMPLE_BYTES == 16 and lg.frame(lg.SAMPLE_TYPE, 0, bytes(9))[:1] == b"\xa5"
    assert struct.calcsize("<BBHI8s8s32s") == lg.RECORDS["session"][1]
    assert BUILD.name == "sil"
