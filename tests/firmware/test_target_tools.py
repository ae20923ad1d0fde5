"""The target report's analysis tools on known inputs (no toolchain or QEMU needed).

The cycle model against the examples of the Cortex-M4 TRM's tables and load/store timing
section, the static longest path on small hand-made graphs, the path names from the status
bits of the generated header, and the planner's domain cases.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pamgen.codegen.cflags import GCC_CONTROLLER_CODEGEN
from pamgen.firmware_c.tools import target_measure
from pamgen.firmware_c.tools.cycles import base_mnemonic, price, trace_cycles
from pamgen.firmware_c.tools.fwtools import Function, m4_source_flags
from pamgen.firmware_c.tools.static_path import NotBoundableError, longest_path
from pamgen.firmware_c.tools.target_paths import category, parse_paths, path_name, status_bits
from pamgen.model import trajectory as tj
from pamgen.model.traj_domain import CLASSES, corner_cases, domain_cases
from tests.support.sil_support import GENERATED, ROOT


@pytest.mark.parametrize(
    "mnem,expected",
    [
        ("vmovhi.f32", ("vmov", True)),
        ("adds.w", ("add", False)),
        ("bls.w", ("b", True)),
        ("bl", ("bl", False)),
        ("bleq", ("bl", True)),
        ("vmls.f32", ("vmls", False)),
        ("teqne", ("teq", True)),
        ("movseq.w", ("mov", True)),
        ("ldrsh.w", ("ldrsh", False)),
        ("ittet", ("it", False)),
        ("vldrle", ("vldr", True)),
        ("popgt", ("pop", True)),
    ],
)
def test_base_mnemonic(mnem, expected):
    assert base_mnemonic(mnem) == expected


def _both(mnem, ops, taken=False, prev=None):
    return price(mnem, ops, taken, prev, 1, True), price(mnem, ops, taken, prev, 3, False)


def test_price_follows_the_trm_tables():
    assert _both("vdiv.f32", "s0, s1, s2") == (14, 14)
    assert _both("vsqrt.f32", "s0, s1") == (14, 14)
    assert _both("vmla.f32", "s0, s1, s2") == (3, 3)
    assert _both("vmul.f32", "s0, s1, s2") == (1, 1)
    assert _both("mla", "r0, r1, r2, r3") == (1, 1)
    assert _both("push", "{r4, r5, lr}") == (4, 4)  # 1 + N
    assert _both("pop", "{r4, pc}", taken=True) == (4, 6)  # 1 + N + P
    assert _both("vpush", "{d8-d15}") == (17, 17)  # 1 + 2N doubles
    assert _both("vldr", "s0, [r0, #4]") == (2, 2)
    assert _both("vldr", "d0, [r0]") == (3, 3)
    assert _both("b.n", "1234", taken=True) == (2, 4)  # 1 + P
    assert _both("beq.n", "1234", taken=False) == (1, 1)  # not taken
    assert _both("it", "hi") == (0, 1)  # folded, or not
    assert _both("sdiv", "r0, r1, r2") == (2, 12)
    assert _both("mov", "pc, r0", taken=True) == (2, 4)


def test_price_pairs_neighbouring_loads_and_stalls_on_a_computed_address():
    # TRM 3.3.2: "LDR R0,[R1]; LDR R1,[R2]: normally three cycles total"
    first = price("ldr", "r0, [r1]", False, None, 1, True)
    second = price("ldr", "r1, [r2]", False, ("ldr", "r0, [r1]"), 1, True)
    assert first + second == 3
    assert price("ldr", "r1, [r2]", False, ("ldr", "r0, [r1]"), 3, False) == 2  # max: no pairing
    # the address register written by the data-processing instruction before: one more cycle
    assert price("ldr", "r0, [r3]", False, ("add", "r3, r3, #4"), 1, True) == 3
    assert price("ldr", "r0, [r3]", False, ("add", "r4, r3, #4"), 1, True) == 2


def _func(lines: list[tuple[int, str, str]], name: str = "f") -> Function:
    size = lines[-1][0] + 2 - lines[0][0]
    return Function(name, lines[0][0], size, list(lines))


def test_trace_cycles_prices_a_taken_branch_and_the_return():
    f = _func(
        [
            (0x100, "cmp", "r0, #0"),
            (0x102, "beq.n", "108 <f+0x8>"),
            (0x104, "vdiv.f32", "s0, s0, s1"),
            (0x108, "bx", "lr"),
        ]
    )
    taken = trace_cycles([0x100, 0x102, 0x108], {"f": f})
    assert taken["instructions"] == 3 and taken["vdiv_vsqrt"] == 0
    assert (taken["min"], taken["max"]) == (1 + 2 + 2, 1 + 4 + 4)
    through = trace_cycles([0x100, 0x102, 0x104, 0x108], {"f": f})
    assert (through["min"], through["max"]) == (1 + 1 + 14 + 2, 1 + 1 + 14 + 4)


def test_longest_path_of_a_diamond_and_the_refusals():
    diamond = _func(
        [
            (0x0, "cmp", "r0, #0"),
            (0x2, "beq.n", "a <f+0xa>"),
            (0x4, "adds", "r0, #1"),
            (0x6, "adds", "r0, #1"),
            (0x8, "b.n", "c <f+0xc>"),
            (0xA, "adds", "r0, #2"),
            (0xC, "bx", "lr"),
        ]
    )
    assert longest_path(diamond) == 6  # cmp, beq, add, add, b, bx
    loop = _func([(0x0, "subs", "r0, #1"), (0x2, "bne.n", "0 <f>"), (0x4, "bx", "lr")])
    with pytest.raises(NotBoundableError, match="cycle"):
        longest_path(loop)
    call = _func([(0x0, "bl", "100 <g>"), (0x4, "bx", "lr")])
    with pytest.raises(NotBoundableError, match="call"):
        longest_path(call)


def test_paths_are_named_by_the_generated_status_bits():
    bits = status_bits(GENERATED / "pam_controller.h")
    assert bits["VALVE_SATURATED"] == 1 and bits["STATE_RESET"] == 32
    assert not any(n.endswith("_MASK") for n in bits)
    reset, sat = bits["STATE_RESET"], bits["VALVE_SATURATED"]
    assert path_name(0, False, bits) == "TRACKING"
    assert path_name(reset | sat, True, bits) == "first sample: VALVE_SATURATED+STATE_RESET"
    assert category(sat, False, bits) == "normal"
    assert category(reset | sat, False, bits) == "re-initialisation"
    assert category(bits["FAULT_REF"] | reset, False, bits) == "fault"
    assert category(bits["RANGE_RETURN"], False, bits) == "range return"
    assert category(bits["Z_IMPLAUSIBLE"] | sat, False, bits) == "implausible sample"
    assert category(bits["REF_LIMITED"] | sat, False, bits) == "governed reference"
    governed_implausible = bits["REF_LIMITED"] | bits["Z_IMPLAUSIBLE"]
    assert category(governed_implausible, False, bits) == "governed reference"
    assert category(0, True, bits) == "first sample"
    stop, brake = bits["SAFE_STOP"], bits["BRAKE_REQUEST"]
    assert category(bits["P_FAULT"] | stop, False, bits) == "pressure fault stop"
    assert category(bits["Z_FAULT"] | bits["Z_FROZEN"] | stop, False, bits) == "encoder fault stop"
    assert category(bits["P_FAULT"] | stop | brake, False, bits) == "hold"
    assert category(bits["Z_FROZEN"] | sat, False, bits) == "frozen encoder"
    assert category(bits["P_FAULT"], False, bits) == "pressure fault bridged"
    assert category(stop | brake, True, bits, started=False) == "not started"
    assert path_name(stop | brake, True, bits, started=False) == (
        "not started: SAFE_STOP+BRAKE_REQUEST"
    )
    # a bit the classification does not know (a later supervision bit) names its own kind
    assert category(1 << 20, False, {**bits, "NEW_REACTION": 1 << 20}) == "NEW_REACTION"


def test_parse_paths():
    text = (
        "paths reps=40 instr_per_count=40 empty_reps=4000 empty_counts=1900 words=16\n"
        "scenario 0 none\nt 0 0 1328 0 424 0\nt 0 1 1330 1 420 0\nsummary scenarios=1\n"
    )
    hdr, names, rows = parse_paths(text)
    assert hdr["reps"] == 40 and names == {0: "none"}
    np.testing.assert_array_equal(rows, [[0, 0, 1328, 0, 424, 0], [0, 1, 1330, 1, 420, 0]])


def test_domain_cases_cover_the_documented_domain():
    rows, labels = domain_cases(5, {"uniform": 50, "log": 50, "rig": 20})
    assert rows.shape == (50 + 50 + 20 + 648, 7)
    assert [int((labels == c).sum()) for c in CLASSES] == [50, 50, 20, 648]
    assert np.all(np.abs(rows[:, :4]) <= tj.FINITE_LIMIT)
    lo, hi = tj.LIMIT_RANGE
    assert np.all((rows[:, 4:] >= lo) & (rows[:, 4:] <= hi))
    again, _ = domain_cases(5, {"uniform": 50, "log": 50, "rig": 20})
    np.testing.assert_array_equal(rows, again)  # seeded
    corners = corner_cases()
    assert len({tuple(r) for r in corners}) == 648
    assert set(corners[:, 4]) == set(tj.LIMIT_RANGE)


def test_object_sizes_look_where_the_build_put_the_generated_objects(monkeypatch, tmp_path):
    """make's M4 objects of GEN's sources lie under obj/<GEN> (an absolute GEN too)."""
    seen: list[str] = []

    def size(*cmd):
        seen.extend(cmd[1:])
        rows = [f"10 2 3 15 f {p}" for p in cmd[1:]]
        return "\n".join(["text data bss dec hex filename", *rows])

    monkeypatch.setattr(target_measure, "tool_output", size)
    rows = target_measure.object_sizes(tmp_path, ("pam_controller",))
    assert seen == [str(tmp_path / "generated" / "pam_controller.o")]
    assert rows == [{"object": "pam_controller", "text": 10, "data": 2, "bss": 3}]
    seen.clear()
    target_measure.object_sizes(tmp_path, ("pam_traj",), "/abs/dir/generated")
    assert seen == [str(tmp_path / "abs" / "dir" / "generated" / "pam_traj.o")]


def test_the_controller_alone_gets_its_codegen_flags():
    """fwtools' images and the generated build files add GCC_CONTROLLER_CODEGEN to the
    controller's source only; embedded.mk's copy of the flags is the same."""
    src = Path("generated")
    assert m4_source_flags(src / "pam_controller.c") == GCC_CONTROLLER_CODEGEN
    assert m4_source_flags(src / "pam_traj.c") == () == m4_source_flags(src / "pam_gains.c")
    mk = (ROOT / "firmware_c" / "embedded.mk").read_text()
    assert f"M4_CTRL_CFLAGS := {' '.join(GCC_CONTROLLER_CODEGEN)}\n" in mk
    cmake = (GENERATED / "CMakeLists.txt").read_text()
    assert f'COMPILE_OPTIONS "{";".join(GCC_CONTROLLER_CODEGEN)}"' in cmake
    assert "pam_controller.c PROPERTIES" in cmake
    sources = (GENERATED / "pam_sources.mk").read_text()
    assert f"PAM_CONTROLLER_GCC_CFLAGS := {' '.join(GCC_CONTROLLER_CODEGEN)}\n" in sources


def test_every_ablation_replaces_functions_that_exist():
    """benchmarks.step_ablation prices a part by replacing its functions: each must exist
    (an ablation that replaced nothing would price nothing). In a process of its own."""
    code = (
        "from benchmarks.step_ablation import ABLATIONS, PATCHES, apply\n"
        "import importlib\n"
        "apply('law_only')\n"
        "for patches in PATCHES.values():\n"
        "    for module, attr, repl in patches:\n"
        "        assert getattr(importlib.import_module(module), attr) is repl\n"
        "assert set(ABLATIONS['law_only']) == set(PATCHES)\n"
    )
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True)
    bad = (
        "import benchmarks.step_ablation as a\n"
        "a.PATCHES['governor'] = (('pamgen.model.governor', 'no_such', None),)\n"
        "a.apply('governor')\n"
    )
    res = subprocess.run([sys.executable, "-c", bad], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode != 0 and "no_such" in res.stderr
