"""The floor count of the printed step (``python -m benchmarks.step_floor``)."""

from __future__ import annotations

import re

from benchmarks.step_floor import (
    GOVERNOR_KERNELS,
    KERNELS,
    MIN_INSTRUCTIONS,
    ROOT,
    RUNTIME_FLOOR,
    RUNTIME_INSTRUCTIONS,
    count,
    line_runs,
    report,
)
from pamgen.model import signals as sg

SNIPPET = """
void pam_kernel_valve_flow(void)
{
}
void pam_kernel_ctrl_update(const pam_params_t *prm, pam_real *status)
{
    const pam_real w0 = state->a;
    const pam_real w1 = prm->b * w0;
    const pam_real w2 = w1 + gains->derived[3];
    const bool w3 = w2 <= prm->b;
    const pam_real w4 = PAM_FMIN(w2, PAM_R(1.0));
    pam_real w7 = PAM_R(0.0);
    pam_real w8 = w0;
    if (w3) {
        const pam_real w5 = w4 / prm->c;
        const pam_real w6 = PAM_SQRT(w5);
        w8 = w6;
    }
    const pam_real w9 = PAM_SELECT(w3, w8, w4);
    const bool w10 = PAM_AND(w3, w3);
    *status = w9;
}
void pam_kernel_ctrl_output(const pam_params_t *prm, pam_real *valve_V)
{
    *valve_V = prm->d;
}
"""


def test_counts_every_sample_and_guarded_work_apart():
    every, guarded = count(SNIPPET)
    assert dict(every.ops) == {
        "move": 2,  # the state read, w8's common value
        "mul": 1,
        "add": 1,
        "compare": 1,
        "minmax": 1,
        "select": 1,
        "logic": 1,
    }
    assert every.fused == 1  # w1 is read once, by the sum
    assert every.reads == {"state->a", "prm->b", "gains->derived[3]", "prm->d"}
    assert every.stores == 2
    assert every.floor() == 1 + 1 + 2 + 3 + 1 - 1 + 4 + 2
    assert dict(guarded.ops) == {"div": 1, "sqrt": 1, "move": 1}
    assert guarded.reads == {"prm->c"}


def test_the_generated_steps_floor_is_below_what_it_costs():
    r = report(ROOT / "generated")
    e = r["every_sample"]
    assert e["ops"]["mul"] > 0 and e["ops"]["compare"] > 0 and e["reads"] > 50
    assert r["floor_every_sample"] == e["floor"] + RUNTIME_INSTRUCTIONS
    assert set(e["ops"]) <= set(MIN_INSTRUCTIONS)
    # the measured M4F tracking step (make target-report) is above its floor, far from it
    assert 400 < r["floor_every_sample"] < 1350


def test_the_whole_steps_floor_counts_the_governor_and_the_law_as_one_function():
    """PAM_FLATTEN inlines the kernels into pam_ctrl_step: a value both read is read once."""
    r = report(ROOT / "generated")
    text = next((ROOT / "generated").glob("*_controller.c")).read_text()
    runs = line_runs(ROOT / "generated")
    gov, _ = count(text, GOVERNOR_KERNELS, runs)
    law, _ = count(text, KERNELS, runs)
    both, _ = count(text, (*GOVERNOR_KERNELS, *KERNELS), runs)
    # the governor's idle test every sample (fig5 mostly rests, the governor idle): its 12
    # comparisons of the sample, the governed sample, the low-pass, the blend and the fit time,
    # 2 instructions each, their reads, and the bounds' flag (a derived constant)
    assert gov.ops["compare"] == 12
    assert r["governor"]["floor"] == gov.floor() > 2 * 12
    assert r["floor_step"] == both.floor() + RUNTIME_INSTRUCTIONS
    shared = law.reads & gov.reads
    assert r["shared_reads"] == len(shared)
    # both read the caller's reference (the governor to test it, the law the governed one,
    # which is the caller's while it passes) and the operating range
    ref = {f"ref->{f.name}" for f in sg.REF}
    assert ref | {"prm->controller_z_min_m", "prm->controller_z_max_m"} <= shared
    assert both.floor() == law.floor() + gov.floor() - len(shared)
    assert RUNTIME_INSTRUCTIONS == sum(RUNTIME_FLOOR.values())


def test_a_block_counts_every_sample_by_how_often_the_fig5_run_ran_it():
    """gcov's counts of the host fig5 loop decide, not the block's syntax: the update ran once
    per sample, a block of the normal path (``if (!c)``) every sample, a rare one never."""
    gen = ROOT / "generated"
    text = next(gen.glob("*_controller.c")).read_text()
    runs = line_runs(gen)
    lines = text.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("void pam_kernel_ctrl_update("))
    end = next(i for i in range(start, len(lines)) if lines[i] == "}")
    assert runs[start + 1] == 6000  # fig5's samples (gcov counts the calls at the signature)
    blocks = [
        i + 1
        for i in range(start, end)
        if re.match(r"^\s+if \(", lines[i]) and re.match(r"^\s+const ", lines[i + 1])
    ]
    normal = [b for b in blocks if lines[b - 1].strip().startswith("if (!") and runs[b + 1] == 6000]
    rare = [b for b in blocks if runs.get(b + 1, 0) == 0]
    assert normal and rare
    every, rest = count(text, ("kernel_ctrl_update",), runs)
    syntax, _ = count(text, ("kernel_ctrl_update",))
    assert sum(every.ops.values()) > sum(syntax.ops.values())  # the normal path's blocks
    assert sum(rest.ops.values()) > 0


def test_the_memory_ideal_floor_groups_each_bases_reads_and_stores():
    """Reads and stores cost ceil(n / 32) per base pointer: a lower bound of the floor."""
    every, _ = count(SNIPPET)
    # reads: state 1, prm 2 (b, d), gains 1 -> 3 block moves; stores: *status, *valve_V -> 2
    assert every.memory_ideal_floor() == every.op_floor() + 3 + 2
    assert every.memory_ideal_floor() == every.floor() - len(every.reads) - every.stores + 5
    many = (
        "void pam_kernel_valve_flow(void)\n{\n}\n"
        "void pam_kernel_ctrl_update(void)\n{\n"
        + "".join(f"    state_next->f{i} = state->f{i};\n" for i in range(40))
        + "}\nvoid pam_kernel_ctrl_output(void)\n{\n}\n"
    )
    e, _ = count(many)
    assert len(e.reads) == 40 and e.stores == 40
    assert e.memory_ideal_floor() == 2 + 2  # 40 values per base: two VLDM, two VSTM
    r = report(ROOT / "generated")
    m = r["memory_ideal"]
    assert m["step"] <= m["law"] + m["governor"] and m["step"] < r["floor_step"]
    assert m["governor_tracker"] > 0 and m["guarded"] > 0


def test_status_words_cost_one_instruction_per_bit():
    text = (
        "void pam_kernel_valve_flow(void)\n{\n}\n"
        "void pam_kernel_ctrl_update(pam_real *status)\n{\n"
        "    const bool w1 = x <= y;\n"
        "    const unsigned int w2 = w1 ? 4u : 0u;\n"
        "    const unsigned int w3 = w1 ? 8u : 0u;\n"
        "    const unsigned int w4 = w2 | w3;\n"
        "    *status = (pam_real)w4;\n}\n"
        "void pam_kernel_ctrl_output(void)\n{\n}\n"
    )
    every, _ = count(text)
    assert every.ops["bits"] == 2 and every.ops["bitor"] == 1 and every.ops["convert"] == 1
    assert every.op_floor() == 2 + 2 + 0 + 1  # the comparison, two bits, the "or", the conversion


def test_the_runtime_floor_is_the_count_of_the_runtime_s_tracking_path():
    """RUNTIME_FLOOR counted from the hand-written runtime's C at the floor's rule: its tracking
    path where the governor is idle (the safe stop's branch, the not-started one and the
    governor's other kernels left out) reads the mode once, makes three comparisons of reals
    (2 each: the two mode tests, the governor's idle flag), four conversions between the status
    words and reals, one or, the SAFE_STOP test and the REF_LIMITED clearing, and one store
    into the state."""
    src = (ROOT / "codegen" / "runtime" / "controller_runtime.c").read_text()
    body = src[src.index("unsigned int pam_ctrl_step(") :]
    body = body[: body.index("\n}\n")]
    stop = body.index("if (state->sup_mode != PAM_SUP_MODE_TRACKING)")
    track = body.index("} else {", stop)  # the tracking branch after the safe stop's
    path = body[body.index("} else {") : stop] + body[track:]
    # the idle branch: the governor's other kernels run in the branch after it
    idle = path.index("if (idle != PAM_R(0.0)) {")
    other = path.index("} else {", idle)
    path = path[:other] + path[path.index("bits = (unsigned int)status;", other) :]
    assert "ref_gov = *ref;" in path and "pam_kernel_ref_governor(" not in path
    compares = body.count("state->sup_mode == PAM_SUP_MODE_NOT_STARTED")  # the two mode tests
    compares += body.count("state->sup_mode != PAM_SUP_MODE_TRACKING")
    compares += path.count("idle != PAM_R(0.0)")
    converts = path.count("(unsigned int)status") + path.count("(pam_real)bits")
    bit_ops = path.count("bits |=") + path.count("& PAM_STATUS_SAFE_STOP") + path.count("&= ~")
    stores = len(re.findall(r"\bstate->\w+ =", path))
    assert (compares, converts, bit_ops, stores) == (3, 4, 3, 1)
    assert 1 + 2 * compares + converts + bit_ops + stores == RUNTIME_INSTRUCTIONS
