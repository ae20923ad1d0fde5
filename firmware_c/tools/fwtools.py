"""Shared helpers of the firmware tools: builds, QEMU runs, output parsing, ELF inspection.

Used by ``target_report.py`` (with ``target_measure.py``, ``target_format.py``),
``stack_usage.py``, processor-in-the-loop (:mod:`pamgen.verify.pil`: ``make pil`` and
``pamgen verify --pil``) and the tests (``tests/firmware/``).

Two ways to build for the Cortex-M4F, with the same flags: ``firmware_c/embedded.mk`` builds the
firmware images of the repository (:func:`make`), :func:`build_m4_image` builds an image from
any sources with the firmware's start-up (the golden-vector runner of ``pamgen verify --pil``,
which must also work from an installed package, where there is no Makefile).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pamgen.codegen.cbuild import BuildError
from pamgen.codegen.cflags import GCC_CONTROLLER_CODEGEN, STRICT_FLAGS
from pamgen.core.resources import firmware_dir

ROOT = Path(__file__).resolve().parents[2]
FW_BUILD = ROOT / "build" / "firmware"
M4_DIR = FW_BUILD / "m4"
#: the images ``make firmware-m4`` builds in :data:`M4_DIR` (cost bench, every path of the
#: step, fig5 firmware, the planner over a file of cases)
M4_IMAGES = ("bench", "paths", "pil", "plans")

CROSS_TOOLS = (
    "arm-none-eabi-gcc",
    "arm-none-eabi-size",
    "arm-none-eabi-objdump",
    "arm-none-eabi-nm",
    "arm-none-eabi-readelf",
    "qemu-system-arm",
    "timeout",
)
#: QEMU machine and the deterministic clock: 1 instruction = 1 ns of virtual time; with
#: sleep=off a WFI jumps to the next timer event instead of waiting in host real time
QEMU_CMD = ("qemu-system-arm", "-M", "mps2-an386", "-nographic", "-icount", "shift=0,sleep=off")
#: SysTick of the MPS2 images counts the 25 MHz processor clock: 40 instructions per count
INSTR_PER_COUNT = 40
CSV_COLUMNS = ("t_s", "z_ref_m", "z_m", "z_meas_m", "p_Pa", "valve_V", "status")
#: the cross compiler and the architecture of the Cortex-M4F build (embedded.mk: M4_CC, M4_ARCH)
M4_CC = "arm-none-eabi-gcc"
M4_ARCH = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
#: code generation of the Cortex-M4F build besides the strict set and the architecture
#: (embedded.mk: M4_CFLAGS without its analysis outputs -fstack-usage, -fcallgraph-info, -MMD)
M4_CODEGEN = ("-O2", "-fno-math-errno", "-ffunction-sections", "-fdata-sections")


def m4_source_flags(src: Path) -> tuple[str, ...]:
    """The flags one source adds to the build's.

    The generated controller's own (:data:`pamgen.codegen.cflags.GCC_CONTROLLER_CODEGEN`,
    embedded.mk: M4_CTRL_CFLAGS); none for any other source.
    """
    return GCC_CONTROLLER_CODEGEN if src.name.endswith("_controller.c") else ()


def cross_toolchain_missing() -> str | None:
    """Return why the Cortex-M4F toolchain cannot be used here, or ``None`` if it can."""
    missing = [t for t in CROSS_TOOLS if shutil.which(t) is None]
    if missing:
        return (
            "not installed: "
            + ", ".join(missing)
            + " (Debian: make deps-embedded, or apt-get install --no-install-recommends "
            "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)"
        )
    rdimon = tool_output(M4_CC, *M4_ARCH, "-print-file-name=librdimon.a").strip()
    if not Path(rdimon).is_absolute():
        return "newlib for arm-none-eabi is not installed (libnewlib-arm-none-eabi)"
    return None


def make(*targets: str, timeout: float = 300.0, jobs: int = 4) -> None:
    """Run ``make -s -jN TARGETS`` in the repository; raise with the output on failure.

    Runs as an independent make (the caller's MAKEFLAGS are dropped), so it also works from
    inside ``make test``.
    """
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    res = subprocess.run(
        ["make", "-s", f"-j{jobs}", "-C", str(ROOT), *targets],
        capture_output=True,
        text=True,
        check=False,
        timeout=timeout,
        env=env,
    )
    if res.returncode != 0:
        raise RuntimeError(f"make {' '.join(targets)} failed:\n{res.stdout}{res.stderr}")


def m4_port_dir() -> Path:
    """The bare-metal port: start-up, C runtime, linker script (``firmware_c/port/cortex_m4``)."""
    return firmware_dir() / "port" / "cortex_m4"


def _build(cmd: list[str]) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise BuildError(f"{' '.join(cmd)}\n{res.stdout}{res.stderr}")


def build_m4_image(
    sources: list[Path],
    out: Path,
    include: tuple[Path, ...] = (),
    defines: tuple[str, ...] = (),
    prefix: str = "pam",
) -> Path:
    """Compile and link a Cortex-M4F image for QEMU mps2-an386, as ``make firmware-m4`` does.

    The sources are compiled with the strict warning set, :data:`M4_CODEGEN` and :data:`M4_ARCH`
    in float (``<PREFIX>_USE_FLOAT``, hard FP) and linked with the port's start-up (vector
    table, FPU on, ``.data``/``.bss``), its C runtime (semihosting stdio, argv,
    ``exit(main())``) and linker script.

    Parameters
    ----------
    sources : list of Path
        C sources of the program (one of them defines ``main``).
    out : Path
        ELF image to write; its objects go to ``<out without suffix>.obj/``, a link map next to it.
    include : tuple of Path
        Include directories (the port's is added).
    defines : tuple of str
        Further macros (``NAME`` or ``NAME=VALUE``).
    prefix : str
        C symbol prefix of the generated code.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    pamgen.codegen.cbuild.BuildError
        With the failing command and the compiler's output.
    """
    port = m4_port_dir()
    cflags = [
        *STRICT_FLAGS,
        *M4_CODEGEN,
        *M4_ARCH,
        f"-D{prefix.upper()}_USE_FLOAT",
        *(f"-D{d}" for d in defines),
        *(f"-I{d}" for d in (*include, port)),
    ]
    obj_dir = out.with_suffix(".obj")
    obj_dir.mkdir(parents=True, exist_ok=True)
    objs = []
    for src in [*sources, port / "crt.c", port / "startup.S"]:
        obj = obj_dir / f"{src.stem}.o"
        flags = M4_ARCH if src.suffix == ".S" else (*cflags, *m4_source_flags(src))
        _build([M4_CC, *flags, "-c", str(src), "-o", str(obj)])
        objs.append(str(obj))
    _build(
        [
            M4_CC,
            *M4_ARCH,
            "--specs=rdimon.specs",
            "-nostartfiles",
            f"-T{port / 'mps2_an386.ld'}",
            "-Wl,--gc-sections",
            f"-Wl,-Map={out.with_suffix('.map')}",
            *objs,
            "-lm",
            "-o",
            str(out),
        ]
    )
    return out


def _qemu_escape(arg: str) -> str:
    return arg.replace(",", ",,")


def run_qemu(
    elf: Path, args: tuple[str, ...] = (), timeout: float = 120.0, extra: tuple[str, ...] = ()
) -> subprocess.CompletedProcess[str]:
    """Run a Cortex-M4F image on QEMU mps2-an386 with semihosting, wrapped in ``timeout``.

    ``args`` become the program's argv[1:] (semihosting command line); the image's exit status
    (newlib exit over semihosting) is the return code; 124 means the run timed out.
    """
    semi = ",".join(
        [
            "enable=on",
            "target=native",
            "arg=" + _qemu_escape(elf.stem),
            *("arg=" + _qemu_escape(a) for a in args),
        ]
    )
    cmd = [
        "timeout",
        "--kill-after=5",
        str(int(timeout)),
        *QEMU_CMD,
        "-semihosting-config",
        semi,
        *extra,
        "-kernel",
        str(elf),
    ]
    return subprocess.run(
        cmd,
        capture_output=True,
        text=True,
        check=False,
        stdin=subprocess.DEVNULL,
        timeout=timeout + 30,
    )


# ---------------------------------------------------------------- output of the fig5 app


@dataclass
class Fig5Run:
    """Parsed output of the fig5 firmware application (app/fig5_main.c)."""

    banner: dict[str, str]
    summary: dict[str, float]
    csv: np.ndarray = field(default_factory=lambda: np.zeros((0, len(CSV_COLUMNS))))
    returncode: int = 0
    text: str = ""

    def col(self, name: str) -> np.ndarray:
        """Column ``name`` of the CSV rows."""
        return self.csv[:, CSV_COLUMNS.index(name)]


def _kv(line: str) -> dict[str, str]:
    return dict(item.split("=", 1) for item in line.split()[1:] if "=" in item)


def parse_fig5(text: str, returncode: int = 0) -> Fig5Run:
    """Parse ``pamfw`` output: banner, optional CSV rows, summary line."""
    banner: dict[str, str] = {}
    summary: dict[str, float] = {}
    rows: list[list[float]] = []
    in_csv = False
    for line in text.splitlines():
        if line.startswith("pamfw:"):
            banner = _kv(line.replace("pamfw:", "pamfw", 1))
        elif line.startswith("csv "):
            in_csv = True
        elif line.startswith("summary "):
            summary = {k: float(v) for k, v in _kv(line).items()}
            in_csv = False
        elif in_csv and line and (line[0].isdigit() or line[0] == "-"):
            rows.append([float(x) for x in line.split(",")])
    csv = np.array(rows, float) if rows else np.zeros((0, len(CSV_COLUMNS)))
    if not summary:
        raise ValueError(f"no summary line in firmware output:\n{text[-2000:]}")
    return Fig5Run(banner, summary, csv, returncode, text)


def run_host(
    precision: str,
    *args: str,
    exe: Path | None = None,
    timeout: float = 60.0,
    env: dict[str, str] | None = None,
) -> Fig5Run:
    """Run the host firmware (``make firmware-host`` first) and parse its output."""
    exe = exe or FW_BUILD / f"host-{precision}" / "pamfw"
    res = subprocess.run(
        [str(exe), *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=timeout,
        env={**os.environ, **(env or {})},
    )
    return parse_fig5(res.stdout + res.stderr, res.returncode)


def run_target(*args: str, timeout: float = 120.0) -> Fig5Run:
    """Run the fig5 firmware on the emulated Cortex-M4F (``make firmware-m4`` first)."""
    res = run_qemu(M4_DIR / "pil.elf", args, timeout=timeout)
    return parse_fig5(res.stdout + res.stderr, res.returncode)


# ---------------------------------------------------------------- ELF inspection


@dataclass
class Function:
    """A function of a linked image, from objdump/nm."""

    name: str
    addr: int
    size: int
    insns: list[tuple[int, str, str]] = field(default_factory=list)  # (addr, mnemonic, operands)
    calls: set[str] = field(default_factory=set)
    words: list[int] = field(default_factory=list)  # literal-pool words

    def frame_bytes(self) -> int:
        """Upper bound of the stack this function itself takes (push, vpush, sub sp)."""
        total = 0
        for _, mnem, ops in self.insns:
            m = mnem.split(".")[0]
            if m in ("push", "vpush") or (m in ("stmdb", "vstmdb") and ops.startswith("sp!")):
                regs = ops[ops.find("{") + 1 : ops.find("}")]
                total += sum(_reg_bytes(r.strip()) for r in regs.split(",") if r.strip())
            elif m == "sub" and re.match(r"sp,\s*(sp,\s*)?#", ops):
                total += int(ops.rsplit("#", 1)[1].split()[0], 0)
            elif m == "str" and re.match(r"\w+,\s*\[sp,\s*#-(\d+)\]!", ops):
                total += int(re.match(r"\w+,\s*\[sp,\s*#-(\d+)\]!", ops).group(1))
        return total


def _reg_bytes(r: str) -> int:
    m = re.fullmatch(r"([sdr])(\d+)-[sdr](\d+)", r)
    if m:
        n = int(m.group(3)) - int(m.group(2)) + 1
        return n * (8 if m.group(1) == "d" else 4)
    return 8 if r.startswith("d") else 4


_FUNC_RE = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
_INSN_RE = re.compile(r"^\s+([0-9a-f]+):\s+(\S+)\s*(.*)$")
_TARGET_RE = re.compile(r"<([^>+]+)>")
_BRANCH = re.compile(r"^(bl|blx|b)(eq|ne|cs|cc|hs|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?(\.w|\.n)?$")


def tool_output(*cmd: str) -> str:
    """Standard output of a binutils command (raises ``CalledProcessError`` on failure)."""
    return subprocess.run(list(cmd), capture_output=True, text=True, check=True).stdout


def read_elf(elf: Path) -> tuple[dict[str, Function], dict[str, tuple[int, int, str]]]:
    """Functions (with instructions, direct calls, literal words) and all sized symbols.

    Returns ``(functions, symbols)`` with ``symbols[name] = (addr, size, nm_type)``.
    """
    nm = tool_output("arm-none-eabi-nm", "-S", "--defined-only", str(elf))
    symbols: dict[str, tuple[int, int, str]] = {}
    for line in nm.splitlines():
        parts = line.split()
        if len(parts) == 4:
            symbols[parts[3]] = (int(parts[0], 16), int(parts[1], 16), parts[2])
    dis = tool_output("arm-none-eabi-objdump", "-d", "--no-show-raw-insn", str(elf))
    funcs: dict[str, Function] = {}
    cur: Function | None = None
    for line in dis.splitlines():
        m = _FUNC_RE.match(line)
        if m:
            name = m.group(2)
            addr = int(m.group(1), 16)
            cur = Function(name, addr, symbols.get(name, (addr, 0, "t"))[1])
            funcs[name] = cur
            continue
        m = _INSN_RE.match(line)
        if m and cur is not None:
            addr, mnem, ops = int(m.group(1), 16), m.group(2), m.group(3)
            ops = ops.split(";")[0].split("@")[0].strip() if mnem != ".word" else ops
            cur.insns.append((addr, mnem, ops))
            if _BRANCH.match(mnem):
                t = _TARGET_RE.search(m.group(3))
                if t and t.group(1) != cur.name:
                    cur.calls.add(t.group(1))
            elif mnem == ".word":
                try:
                    cur.words.append(int(ops.split()[0], 16))
                except (ValueError, IndexError):
                    pass
    return funcs, symbols


def closure(
    funcs: dict[str, Function], symbols: dict[str, tuple[int, int, str]], roots: tuple[str, ...]
) -> tuple[list[str], list[str]]:
    """Functions reachable from ``roots`` and the data objects they reference.

    Edges are direct calls and function addresses in literal pools; data objects are found
    through the literal pools too.
    """
    by_addr = {f.addr: n for n, f in funcs.items()}
    data = sorted(
        ((a, s, n) for n, (a, s, t) in symbols.items() if t in "rRdDbB" and s > 0),
        key=lambda x: x[0],
    )
    seen: list[str] = []
    objs: set[str] = set()
    todo = [r for r in roots if r in funcs]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.append(f)
        todo.extend(sorted(c for c in funcs[f].calls if c in funcs))
        for w in funcs[f].words:
            if w < 0x400:  # small constants, not addresses (the vector table is at 0)
                continue
            if (w & ~1) in by_addr and w & 1:
                todo.append(by_addr[w & ~1])
            for a, s, n in data:
                if a <= w < a + s:
                    objs.add(n)
    return seen, sorted(objs)
