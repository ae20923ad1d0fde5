"""The identification experiments on the Cortex-M4F: flash, RAM and stack (issue 29).

A small addition to ``target_report.py``: when ``make experiments-m4`` has built
``build/firmware/m4/experiments.elf`` (the sequencer of ``pamgen experiments``, the firmware's
experiment loop, the simulated board), :func:`experiments_report` measures what a firmware adds
to run the experiments: the generated objects and the loop (the simulated board and plant are
not counted), the code and tables reachable from ``pam_exp_step``, the caller-owned state and
the worst-case stack of one sample.
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

from pamgen.firmware_c.tools import stack_usage
from pamgen.firmware_c.tools.fwtools import closure, read_elf
from pamgen.firmware_c.tools.target_measure import image_size
from pamgen.model.experiment_keys import EXPERIMENTS

#: the program and its settings (constant data)
TABLES = ("pam_exp_program", "pam_exp_config")
#: what a firmware adds for the experiments (paths below the object directory)
OBJECTS = ("build/experiments/pam_experiments.o", "firmware_c/app/exp_loop.o")


def _size(obj: Path) -> dict[str, int | str]:
    line = (
        subprocess.run(["arm-none-eabi-size", str(obj)], capture_output=True, text=True, check=True)
        .stdout.splitlines()[1]
        .split()
    )
    return {"object": obj.name, "text": int(line[0]), "data": int(line[1]), "bss": int(line[2])}


def experiments_report(build: Path) -> dict | None:
    """Flash, RAM and stack of the experiments, or None when their image is not built."""
    m4 = build / "m4"
    elf, obj = m4 / "experiments.elf", m4 / "obj"
    if not elf.exists():
        return None
    funcs, symbols = read_elf(elf)
    step_funcs, _ = closure(funcs, symbols, ("pam_exp_step",))
    own = [n for n in funcs if n.startswith(("pam_exp_", "pam_fw_exp_")) and n not in TABLES]
    nodes = stack_usage.read_gcc(obj)
    worst = stack_usage.analyse(obj, elf, ["pam_exp_step"])
    root = Path(build).resolve().parents[0]
    manifest = root / "experiments" / "MANIFEST.json"
    sched = json.loads(manifest.read_text()) if manifest.exists() else {}
    return {
        "objects": [_size(obj / o) for o in OBJECTS if (obj / o).exists()],
        "sequencer_code": sum(funcs[n].size for n in own),
        "reachable_code": sum(funcs[n].size for n in step_funcs),
        "tables": {n: symbols[n][1] for n in TABLES if n in symbols},
        "loop_frame": nodes["pam_fw_exp_tick"].frame if "pam_fw_exp_tick" in nodes else None,
        "state_bytes": symbols.get("app", (0, 0, ""))[1],
        "stack": {
            r: {
                "total": w.total,
                "text": stack_usage.format_worst(r, w),
                "unbounded": w.unbounded,
                "unknown": w.unknown,
            }
            for r, w in worst.items()
        },
        "image": image_size(elf),
        "experiments_file": sched.get("experiments_file", "?"),
        "schedule_sha256": sched.get("schedule_sha256", "?")[:16],
    }


def format_experiments(r: dict | None) -> str:
    """The report's section (empty without the image)."""
    if r is None:
        return ""
    objs = ", ".join(
        f"{o['object']} {o['text']} B text / {o['data'] + o['bss']} B RAM" for o in r["objects"]
    )
    tables = ", ".join(f"{n} {b} B" for n, b in r["tables"].items())
    lines = [
        "",
        f"Identification experiments ({', '.join(EXPERIMENTS)}; schedule {r['experiments_file']},"
        f" {r['schedule_sha256']}):",
        f"  flash:  {objs}",
        f"          sequencer code {r['sequencer_code']} B and tables ({tables}); with the "
        f"controller, planner and libm it calls, {r['reachable_code']} B reachable from "
        "pam_exp_step",
        f"  RAM:    caller-owned state (pam_fw_exp_t with its log queue) {r['state_bytes']} B",
    ]
    lines += [f"  stack:  {w['text']}" for w in r["stack"].values()]
    lines.append(f"          the loop (pam_fw_exp_tick) adds {r['loop_frame']} B and the HAL's")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print the section (``make experiments-m4`` first)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", type=Path, default=Path("build/firmware"))
    rep = experiments_report(ap.parse_args(argv).build)
    if rep is None:
        print("no build/firmware/m4/experiments.elf: run `make experiments-m4` first")
        return 1
    print(format_experiments(rep).lstrip("\n"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
