"""The binary log of the identification experiments: its records, defined once.

The generated sequencer writes these records (``<prefix>_experiments.h`` prints this table) and
``pamgen log2data`` reads them (:mod:`pamgen.identify.exp_log`).  Every record is framed as

    0xA5, type (u8), len (u8), seq (u16) | payload (len bytes) | CRC-16 (u16)

little-endian, the CRC (CRC-16/CCITT-FALSE: polynomial 0x1021, initial 0xFFFF, no reflection)
over the header and the payload, ``seq`` counting every record modulo 65536.  A damaged byte
fails the CRC; a lost record leaves a gap in ``seq``.  The sample record is 16 bytes: at the
logging rates of the default schedule at most 8000 B/s, 69 % of a 115,200-baud UART
(11,520 B/s at 8N1).
"""

from __future__ import annotations

import binascii
import math
import struct

#: the experiments, in the order they run (stated and enforced by the generated sequencer): the
#: experiment codes of the records
EXPERIMENTS = ("valve", "volume", "area", "friction")
SYNC = 0xA5
#: header (sync, type, len, seq) and CRC, bytes
HEADER = struct.Struct("<BBBH")
OVERHEAD = HEADER.size + 2
FORMAT_VERSION = 1
RIG_NAME_LEN = 32
#: position, pressure and voltage resolution of a sample, SI units
Z_LSB_M, P_LSB_PA, U_LSB_V = 1.0e-6, 1.0, 0.5e-3

#: record name -> (type code, payload layout); SAMPLE's type carries 4 flag bits
SESSION = struct.Struct(f"<BBHI8s8s{RIG_NAME_LEN}s")
RUN_BEGIN = struct.Struct("<BBHHHI5f")
RUN_END = struct.Struct("<HIBf")
EVENT = struct.Struct("<BBHHIff")
SAMPLE_TYPE = 0x10
SAMPLE_LEN = 9  # index (u8), z (i24), p (u24), U (i16)
RECORDS: dict[str, tuple[int, int]] = {
    "session": (1, SESSION.size),
    "run_begin": (2, RUN_BEGIN.size),
    "run_end": (3, RUN_END.size),
    "operator": (4, EVENT.size),
    "operator_ack": (5, EVENT.size),
    "edge": (6, EVENT.size),
    "abort": (7, EVENT.size),
    "end": (8, EVENT.size),
    "sample": (SAMPLE_TYPE, SAMPLE_LEN),
}
SAMPLE_BYTES = OVERHEAD + SAMPLE_LEN
#: the record types by code (SAMPLE: any 0x10..0x1F)
BY_CODE = {code: name for name, (code, _) in RECORDS.items()}

#: abort reasons: name -> (code, meaning); the meanings are the sequencer's abort texts
ABORTS: dict[str, tuple[int, str]] = {
    "none": (0, "none"),
    "nonfinite": (1, "a measurement is not finite"),
    "pressure": (2, "the pressure exceeds the abort limit"),
    "position": (3, "the position left the abort range"),
    "timeout": (4, "a step did not reach its end within its time-out"),
    "no_flow": (5, "the valve did not flow up to the creep's give-up voltage"),
    "no_liftoff": (6, "the trolley did not lift off at the expected pressure"),
    "tracking": (7, "the tracking error of a move exceeds the abort limit"),
    "controller": (8, "the controller reported a fault"),
    "gains": (9, "the controller's gains for the load are not usable"),
    "operator": (10, "the operator aborted"),
    "operator_timeout": (11, "an operator step was not acknowledged in time"),
    "params": (12, "the parameters differ from those the experiments were generated from"),
    "start": (
        13,
        "the controller refused to start: a reading outside validity, or a pressure that does "
        "not hold the load set",
    ),
    "supervision": (
        14,
        "the controller's sensor supervision stopped the move: a persistent sensor fault",
    ),
}
#: how a run ended (RUN_END)
END_REASONS = {0: "condition", 1: "time", 2: "aborted"}
#: sample flags
FLAGS = {"creep": 1, "fault": 2, "saturated": 4, "not_tracking": 8}


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (the C ``<prefix>_exp_crc16``).

    ``binascii.crc_hqx`` is this CRC (polynomial 0x1021, no reflection) from the initial value
    given; the check value of ``b"123456789"`` is 0x29B1.

    Parameters
    ----------
    data : bytes
        Header and payload of a record.

    Returns
    -------
    int
        The CRC, 0..65535.
    """
    return binascii.crc_hqx(data, 0xFFFF)


def frame(code: int, seq: int, payload: bytes) -> bytes:
    """One framed record (what the sequencer writes; the reader's tests build logs with it)."""
    head = HEADER.pack(SYNC, code, len(payload), seq & 0xFFFF)
    return head + payload + struct.pack("<H", crc16(head + payload))


def sample_payload(index: int, z_m: float, p_pa: float, u_v: float) -> bytes:
    """The payload of a SAMPLE record (quantised as the sequencer does)."""

    def q(x: float, lsb: float, lo: int, hi: int) -> int:
        return min(max(math.floor(x / lsb + 0.5), lo), hi)

    z = q(z_m, Z_LSB_M, -(1 << 23), (1 << 23) - 1) & 0xFFFFFF
    p = q(p_pa, P_LSB_PA, 0, (1 << 24) - 1)
    u = q(u_v, U_LSB_V, -32768, 32767)
    return (
        bytes([index & 0xFF])
        + z.to_bytes(3, "little")
        + p.to_bytes(3, "little")
        + struct.pack("<h", u)
    )


def decode_sample(payload: bytes) -> tuple[int, float, float, float]:
    """(index mod 256, z [m], p [Pa], U [V]) of a SAMPLE payload."""
    z = int.from_bytes(payload[1:4], "little", signed=True)
    p = int.from_bytes(payload[4:7], "little")
    (u,) = struct.unpack("<h", payload[7:9])
    return payload[0], z * Z_LSB_M, p * P_LSB_PA, u * U_LSB_V
