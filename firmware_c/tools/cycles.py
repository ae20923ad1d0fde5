"""Cortex-M4F cycles of an executed instruction trace, from the documented cycle counts.

QEMU counts instructions, not cycles.  This module prices each executed instruction of an exact
trace (:mod:`exec_trace`) with the cycle counts ARM documents for the Cortex-M4 with FPU, zero
wait states:

* ARM DDI 0439B, *Cortex-M4 Technical Reference Manual* r0p1, section 3.3.1, Table 3-1
  "Cortex-M4 instruction set summary": data processing, multiply and multiply-accumulate
  (``MLA``, ``SMLAL``...: 1), divide 2-12, ``LDR``/``STR`` 2, ``LDRD``/``STRD`` and
  ``LDM``/``STM``/``PUSH``/``POP`` 1 + N, branches 1 + P (a conditional branch not taken: 1),
  ``IT`` 1 (0 when folded), where P, the pipeline refill, is 1 to 3 cycles; note (b):
  neighbouring single loads and stores pipeline, each after the first completing in one cycle;
  section 3.3.2 "Load/store timings": a load or store whose address register the preceding
  data-processing instruction wrote stalls one cycle;
* the same manual, section 7.2.3, Table 7-1 "FPU instruction set": ``VADD``, ``VSUB``,
  ``VMUL``, ``VNMUL``, ``VABS``, ``VNEG``, ``VCMP``, ``VCVT``, ``VMOV``, ``VMRS`` 1 (``VMOV`` of
  two core registers 2), ``VMLA``/``VMLS``/``VFMA``/``VFMS`` and their negated forms 3,
  ``VDIV.F32`` and ``VSQRT.F32`` 14, ``VLDR.32``/``VSTR.32`` 2 (``.64``: 3), ``VLDM``/``VSTM``/
  ``VPUSH``/``VPOP`` 1 + N single registers (1 + 2N doubles).

Two bounds, because P and the pairing are not fixed by the trace: ``min`` takes P = 1, folded
``IT`` and the pipelined neighbouring loads/stores; ``max`` takes P = 3, no folding, no
pairing and 12-cycle integer divides.  Not modelled (stated in the report): flash wait states
(none on the MPS2 and in the tables; an STM32F4 at 168 MHz adds them, mostly hidden by its
flash accelerator), and FPU result latencies beyond issue (an instruction that uses a
``VDIV`` result waits for it, which the 14 cycles charged to the ``VDIV`` cover).  A
conditional instruction that fails its condition is charged as executed.
"""

from __future__ import annotations

import re
from collections import Counter

from pamgen.firmware_c.tools.fwtools import Function

COND = frozenset("eq ne cs hs cc lo mi pl vs vc hi ls ge lt gt le al".split())
_DATA = frozenset(
    """mov movw movt mvn add addw adc adr sub subw sbc rsb mul mla mls smull umull smlal
    umlal ssat usat cmp cmn and eor orr orn bic tst teq lsl lsr asr ror rrx clz sxtb sxth
    uxtb uxth uxtah sxtah ubfx sbfx bfi bfc rev rev16 revsh rbit neg nop sel uadd8 usub8 qadd
    qsub mrs msr cpsie cpsid pld""".split()
)
_LOAD1 = frozenset("ldr ldrb ldrh ldrsb ldrsh ldrex".split())
_STORE1 = frozenset("str strb strh strex".split())
_MULTI = frozenset("ldm ldmia ldmdb ldmfd stm stmia stmdb stmfd push pop".split())
_BRANCH = frozenset("b bl blx bx cbz cbnz tbb tbh".split())
_FP1 = frozenset("vabs vadd vsub vmul vnmul vneg vcmp vcmpe vcvt vmov vmrs vmsr".split())
_FP3 = frozenset("vmla vmls vnmla vnmls vfma vfms vfnma vfnms".split())
_FP14 = frozenset(("vdiv", "vsqrt"))
_FPMULTI = frozenset("vldm vldmia vldmdb vstm vstmia vstmdb vpush vpop".split())
_KNOWN = (
    _DATA | _LOAD1 | _STORE1 | _MULTI | _BRANCH | _FP1 | _FP3 | _FP14 | _FPMULTI
    | {"ldrd", "strd", "vldr", "vstr", "udiv", "sdiv", "bkpt", "dsb", "dmb", "isb", "wfi", "svc"}
)  # fmt: skip
_IT = re.compile(r"^it[te]{0,3}$")
_REG = re.compile(r"\b([rsd]\d+|sp|lr|pc|ip|fp|sl)\b")


def base_mnemonic(mnemonic: str) -> tuple[str, bool]:
    """The mnemonic without width/type suffixes, flag-setting ``s`` and condition code.

    Returns ``(base, conditional)``: ``"vmovhi.f32"`` -> ``("vmov", True)``, ``"adds.w"`` ->
    ``("add", False)``, ``"bls.w"`` -> ``("b", True)``.
    """
    m = mnemonic.split(".")[0]
    if _IT.match(m):
        return "it", False
    cond = False
    if m not in _KNOWN and m[-2:] in COND and (m[:-2] in _KNOWN or m[:-3] in _KNOWN):
        m, cond = m[:-2], True
    if m not in _KNOWN and m.endswith("s") and m[:-1] in _KNOWN:
        m = m[:-1]
    return m, cond


def _reg_list(ops: str) -> list[str]:
    inner = ops[ops.find("{") + 1 : ops.find("}")]
    regs: list[str] = []
    for part in inner.split(","):
        part = part.strip()
        m = re.fullmatch(r"([rsd])(\d+)-[rsd](\d+)", part)
        if m:
            regs += [f"{m.group(1)}{i}" for i in range(int(m.group(2)), int(m.group(3)) + 1)]
        elif part:
            regs.append(part)
    return regs


def _address_reg(ops: str) -> str | None:
    m = re.search(r"\[(\w+)", ops)
    return m.group(1) if m else None


def _dest(ops: str) -> str | None:
    m = _REG.match(ops.strip())
    return m.group(1) if m else None


def price(mnem: str, ops: str, taken: bool, prev: tuple[str, str] | None, p: int,
          pair: bool) -> int:  # fmt: skip
    """Cycles of one executed instruction.

    Parameters
    ----------
    mnem, ops : str
        The instruction as objdump prints it.
    taken : bool
        Whether execution did not continue at the next instruction (a taken branch, a return).
    prev : (str, str) or None
        The instruction executed before it.
    p : int
        Pipeline refill cycles (1 to 3).
    pair : bool
        Whether neighbouring single loads/stores pipeline and ``IT`` folds (the ``min`` bound).
    """
    base, _ = base_mnemonic(mnem)
    pbase = base_mnemonic(prev[0])[0] if prev else ""
    single = base in _LOAD1 | _STORE1 | {"vldr", "vstr"}
    stall = 0
    if base in _LOAD1 | _STORE1 | {"vldr", "vstr", "ldrd", "strd"} and prev and pbase in _DATA:
        addr = _address_reg(ops)
        stall = 1 if addr is not None and addr != "pc" and _dest(prev[1]) == addr else 0
    if base in _DATA:
        return 1 + (p if _dest(ops) == "pc" else 0)
    if base == "it":
        return 0 if pair else 1
    if base in ("udiv", "sdiv"):
        return 2 if pair else 12
    if single:
        wide = base in ("vldr", "vstr") and ops.strip().startswith("d")
        cyc = 3 if wide else 2
        if pair and prev and base_mnemonic(prev[0])[0] in _LOAD1 | _STORE1 | {"vldr", "vstr"}:
            cyc -= 1
        return cyc + stall + (p if base in _LOAD1 and _dest(ops) == "pc" else 0)
    if base in ("ldrd", "strd"):
        return 3 + stall
    if base in _MULTI:
        regs = _reg_list(ops)
        return 1 + len(regs) + (p if "pc" in regs else 0)
    if base in _FPMULTI:
        regs = _reg_list(ops)
        return 1 + sum(2 if r.startswith("d") else 1 for r in regs)
    if base in _BRANCH:
        if base in ("tbb", "tbh"):
            return 2 + p
        return 1 + (p if taken else 0)
    if base in _FP14:
        return 14
    if base in _FP3:
        return 3
    if base in _FP1:
        return 2 if base == "vmov" and len(_REG.findall(ops)) == 4 else 1
    return 1


def trace_cycles(call: list[int], funcs: dict[str, Function]) -> dict:
    """Cycle bounds of one executed call (program counters in order) and what they consist of.

    Returns ``{"instructions", "min", "max", "vdiv_vsqrt", "loads_stores", "taken"}``: the
    bounds as in the module docstring, the 14-cycle instructions executed, the single and
    multiple loads/stores executed and the taken branches (and returns).
    """
    insn: dict[int, tuple[str, str]] = {}
    nxt: dict[int, int] = {}
    for f in funcs.values():
        for (a, m, o), (b, _, _) in zip(f.insns, f.insns[1:], strict=False):
            insn[a], nxt[a] = (m, o), b
        if f.insns:
            a, m, o = f.insns[-1]
            insn[a], nxt[a] = (m, o), f.addr + f.size
    lo = hi = 0
    kinds: Counter[str] = Counter()
    prev: tuple[str, str] | None = None
    for i, pc in enumerate(call):
        m, o = insn[pc]
        taken = i + 1 == len(call) or call[i + 1] != nxt[pc]
        base, _ = base_mnemonic(m)
        lo += price(m, o, taken, prev, 1, True)
        hi += price(m, o, taken, prev, 3, False)
        if base in _FP14:
            kinds["vdiv_vsqrt"] += 1
        if base in _LOAD1 | _STORE1 | _MULTI | _FPMULTI | {"vldr", "vstr", "ldrd", "strd"}:
            kinds["loads_stores"] += 1
        if taken and base in _BRANCH | _MULTI | _LOAD1:
            kinds["taken"] += 1
        prev = (m, o)
    return {"instructions": len(call), "min": lo, "max": hi, **{k: kinds[k] for k in
            ("vdiv_vsqrt", "loads_stores", "taken")}}  # fmt: skip
