"""The generated experiment sequencer sample by sample (ctypes): the operator handshake, every
safety limit aborting with the valve at its safe voltage, the records it writes, the CRC, and
the output transaction of ``pamgen experiments``."""

from __future__ import annotations

import ctypes
import math
import struct

import numpy as np
import pytest

from pamgen.cli.main import main
from pamgen.codegen.cbuild import compile_c
from pamgen.codegen.experiments import write_experiments
from pamgen.codegen.outdir import OutputError
from pamgen.model import experiment_log as lg
from pamgen.model.experiment_file import ExperimentFileError
from pamgen.model.parameters import runtime_fields
from tests.support.experiments_support import experiments_dir
from tests.support.sil_support import BUILD, GENERATED, PARAMS_FILE

ABORTS = {name: code for name, (code, _) in lg.ABORTS.items()}


class Input(ctypes.Structure):
    _fields_ = [
        ("z_m", ctypes.c_double),
        ("p_Pa", ctypes.c_double),
        ("operator_answer", ctypes.c_int32),
    ]


class Output(ctypes.Structure):
    _fields_ = [
        ("valve_V", ctypes.c_double),
        ("result", ctypes.c_uint32),
        ("abort_reason", ctypes.c_uint32),
        ("ask", ctypes.c_uint32),
        ("ask_value", ctypes.c_double),
        ("n_log", ctypes.c_uint32),
        ("log", ctypes.c_uint8 * 160),
    ]


class Sequencer:
    """The compiled sequencer with the reference rig's parameters."""

    def __init__(self, lib: ctypes.CDLL, prm: ctypes.Array | None = None) -> None:
        self.lib = lib
        n = len(runtime_fields())  # PAM_N_PARAMS reals
        default = (ctypes.c_double * n).in_dll(lib, "pam_default_params")
        self.prm = prm if prm is not None else (ctypes.c_double * n)(*default[:n])
        self.state = (ctypes.c_uint8 * 65536)()
        self.out = Output()
        self.records: list[tuple[str, bytes]] = []
        self.rc = lib.pam_exp_init(self.prm, 0, self.state)

    def step(self, z: float, p: float, answer: int = 0) -> Output:
        self.lib.pam_exp_step(
            self.prm, self.state, ctypes.byref(Input(z, p, answer)), ctypes.byref(self.out)
        )
        data = bytes(self.out.log[: self.out.n_log])
        i = 0
        while i < len(data):  # every record of a sample is framed and checked
            _, code, length, _ = lg.HEADER.unpack_from(data, i)
            end = i + lg.HEADER.size + length
            (crc,) = struct.unpack_from("<H", data, end)
            assert crc == lg.crc16(data[i:end])
            name = lg.BY_CODE[code & 0xF0 if code >= lg.SAMPLE_TYPE else code]
            self.records.append((name, data[i + lg.HEADER.size : end]))
            i = end + 2
        return self.out

    def kinds(self) -> list[str]:
        return [k for k, _ in self.records]


@pytest.fixture(scope="module")
def lib():
    srcs = sorted(experiments_dir().glob("*.c")) + sorted(GENERATED.glob("*.c"))
    so = compile_c(
        srcs, BUILD / "libpamexp_test.so", "double", include=[experiments_dir(), GENERATED]
    )
    dll = ctypes.CDLL(str(so))
    vp = ctypes.c_void_p
    dll.pam_exp_init.argtypes = [vp, ctypes.c_uint32, vp]
    dll.pam_exp_init.restype = ctypes.c_uint32
    dll.pam_exp_step.argtypes = [vp, vp, vp, vp]
    dll.pam_exp_step.restype = ctypes.c_uint32
    dll.pam_exp_crc16.argtypes = [ctypes.c_char_p, ctypes.c_uint32]
    dll.pam_exp_crc16.restype = ctypes.c_uint16
    dll.pam_exp_abort_text.restype = ctypes.c_char_p
    dll.pam_exp_abort_text.argtypes = [ctypes.c_uint32]
    return dll


P0, U_MIN, U_SAFE = 101325.0, -5.0, 0.12


def test_crc_is_the_python_readers(lib):
    rng = np.random.default_rng(11)
    for n in (0, 1, 5, 16, 63, 200):
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        assert lib.pam_exp_crc16(data, n) == lg.crc16(data)
    assert lib.pam_exp_crc16(b"123456789", 9) == 0x29B1  # the CRC's check value


def test_starts_with_the_session_and_asks_the_operator(lib):
    s = Sequencer(lib)
    assert s.rc == 0
    out = s.step(0.0, P0)
    assert out.result == 1 and out.ask == 1  # WAITING, CONNECT_VESSEL
    assert out.ask_value == pytest.approx(0.01)  # the vessel's volume, m^3
    assert out.valve_V == U_MIN  # vented while the operator works
    assert s.kinds() == ["session", "operator"]
    ver, first, nsteps, period, _, pdig, rig = lg.SESSION.unpack(s.records[0][1])
    assert (ver, first, period) == (lg.FORMAT_VERSION, 0, 1000)
    assert rig.rstrip(b"\0") == b"params/reference_rig.toml"
    for _ in range(50):  # waits as long as it takes
        assert s.step(0.0, P0).result == 1
    out = s.step(0.0, P0, answer=1)
    assert out.result == 0 and out.ask == 0 and s.kinds()[-1] == "operator_ack"


def test_operator_abort_commands_the_safe_voltage(lib):
    s = Sequencer(lib)
    s.step(0.0, P0)
    out = s.step(0.0, P0, answer=-1)
    assert out.result == 3 and out.abort_reason == ABORTS["operator"]
    assert out.valve_V == U_SAFE
    assert s.kinds()[-1] == "abort"
    for _ in range(5):  # and stays there
        assert s.step(0.0, P0, answer=1).valve_V == U_SAFE
    assert lib.pam_exp_abort_text(ABORTS["operator"]) == b"the operator aborted"


@pytest.mark.parametrize(
    ("z", "p", "reason"),
    [
        (0.0, 9.0e5, "pressure"),  # above limits.pressure_abort_Pa (supply + 50 kPa)
        (-0.01, P0, "position"),
        (0.40, P0, "position"),
        (math.nan, P0, "nonfinite"),
        (0.0, math.inf, "nonfinite"),
    ],
)
def test_every_limit_aborts_at_once_with_the_safe_voltage(lib, z, p, reason):
    s = Sequencer(lib)
    s.step(0.0, P0)
    s.step(0.0, P0, answer=1)  # the vessel's first vent
    out = s.step(z, p)
    assert out.result == 3 and out.abort_reason == ABORTS[reason]
    assert out.valve_V == U_SAFE
    code, _exp, step, _run, _tick, value, limit = lg.EVENT.unpack(s.records[-1][1])
    assert s.records[-1][0] == "abort" and code == ABORTS[reason] and step == 1


def test_a_step_that_never_ends_times_out(lib):
    s = Sequencer(lib)
    s.step(0.0, P0)
    s.step(0.0, P0, answer=1)
    n = 0
    while s.out.result == 0 and n < 70_000:  # the vent never gets below ambient + 30 kPa
        s.step(0.0, 3.0e5)
        n += 1
    assert s.out.abort_reason == ABORTS["timeout"]
    assert n == pytest.approx(60_000, abs=2)  # VENT_TIMEOUT_S at 1 kHz
    assert s.out.valve_V == U_SAFE


def test_a_valve_run_is_logged_and_closed(lib):
    s = Sequencer(lib)
    s.step(0.0, P0)
    s.step(0.0, P0, answer=1)
    k, begun = 0, False
    while k < 40_000:
        p = P0 + 1.0 * k if begun else P0  # a slow fill once the run has begun
        n_before = len(s.records)
        s.step(0.0, p + 50.0 * ((k % 7) - 3))  # noise keeps the vent's rate test honest
        new = [n for n, _ in s.records[n_before:]]
        begun = begun or "run_begin" in new
        k += 1
        if "run_end" in new:
            break
    exp, d, run, step, every, _tick, u, *_ = lg.RUN_BEGIN.unpack(dict(s.records)["run_begin"])
    assert (exp, d, run, step, every) == (0, 1, 1, 3, 5)  # valve, filling, run 1, 200 Hz
    assert u == pytest.approx(0.12)  # the inside-the-dead-zone run comes first
    samples = [b for n, b in s.records if n == "sample"]
    r, count, reason, _ = lg.RUN_END.unpack(dict(s.records)["run_end"])
    assert count == len(samples) == 12_000 // 5  # the run's 12 s at 200 Hz: no flow, full length
    assert reason == 1  # ended by its scheduled time, not an abort
    idx = [lg.decode_sample(b)[0] for b in samples]
    assert idx == [i % 256 for i in range(count)]


def test_parameters_of_another_rig_are_refused(lib):
    n = len(runtime_fields())
    default = (ctypes.c_double * n).in_dll(lib, "pam_default_params")
    prm = (ctypes.c_double * n)(*default[:n])
    names = [f.c_ref for f in runtime_fields()]
    prm[names.index("valve_zero_shift_V")] = 0.2
    s = Sequencer(lib, prm)
    assert s.rc == ABORTS["params"]
    out = s.step(0.0, P0)
    assert out.result == 3 and out.valve_V == pytest.approx(U_SAFE)
    # the log says why: the session, then the abort with its reason, once
    assert s.kinds() == ["session", "abort"]
    assert lg.EVENT.unpack(s.records[1][1])[0] == ABORTS["params"]
    s.step(0.0, P0)
    assert s.kinds() == ["session", "abort"]


def test_the_command_exits_2_naming_every_bad_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[area]\nloads_kg = [30, -5]\nopnening_V = 3\n[valv]\n", encoding="utf-8")
    rc = main(["experiments", "--experiments", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and not (tmp_path / "o").exists()
    assert "area.opnening_V: unknown key (did you mean 'opening_V'?)" in err
    assert "[valv]: unknown table" in err and "area.loads_kg[1]: must be > 0, got -5" in err
    assert main(["experiments", "--out", str(tmp_path / "o"), "-q"]) == 0
    assert "145 steps" in capsys.readouterr().out


def test_output_is_replaced_as_a_transaction(tmp_path):
    out = tmp_path / "exp"
    write_experiments(PARAMS_FILE, None, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    bad = tmp_path / "bad.toml"
    bad.write_text("[area]\nloads_kg = [1]\n", encoding="utf-8")
    with pytest.raises(ExperimentFileError):
        write_experiments(PARAMS_FILE, bad, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    (out / "notes.txt").write_text("mine", encoding="utf-8")
    with pytest.raises(OutputError, match="notes.txt"):
        write_experiments(PARAMS_FILE, None, out)
    assert (out / "notes.txt").read_text(encoding="utf-8") == "mine"
    (out / "notes.txt").unlink()
    (out / "pam_experiments.c").write_text("edited", encoding="utf-8")
    with pytest.raises(OutputError):
        write_experiments(PARAMS_FILE, None, out)
    write_experiments(PARAMS_FILE, None, out, force=True)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
