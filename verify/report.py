"""Results of the verification checks and their JUnit XML report."""

from __future__ import annotations

import time
import traceback
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


class VerifyInputError(Exception):
    """Bad input of ``pamgen verify`` / ``pamgen vectors`` (exit code 2)."""


@dataclass
class CheckResult:
    """Outcome of one check (one JUnit testcase).

    Attributes
    ----------
    name : str
        Check name, e.g. ``sil.double.ctrl_update``.
    passed : bool
        Whether the check passed (ignored when ``skipped``).
    message : str
        One line: what was compared and the worst case, or why it failed or was skipped.
    properties : dict
        Figures of the check (maximum errors, tolerances, number of points, ...).
    details : str
        Longer text (a diff, compiler output); goes to the testcase's system-out.
    skipped : bool
        The check could not run here (e.g. no cross toolchain); not a failure.
    seconds : float
        Wall time.
    """

    name: str
    passed: bool
    message: str = ""
    properties: dict[str, float | int | str] = field(default_factory=dict)
    details: str = ""
    skipped: bool = False
    seconds: float = 0.0

    @property
    def status(self) -> str:
        """``PASS``, ``FAIL`` or ``SKIP``."""
        if self.skipped:
            return "SKIP"
        return "PASS" if self.passed else "FAIL"


def result_of(
    name: str, parts: dict[str, Any], props: dict | None = None, label_single: bool = False
) -> CheckResult:
    """One check's result from its comparisons (:class:`pamgen.verify.tolerances.Comparison`).

    Parameters
    ----------
    name : str
        Check name.
    parts : dict
        A comparison per compared output, by label.
    props : dict, optional
        Further properties (what the sample exercised).
    label_single : bool
        Prefix the properties with the label also when there is one comparison only.

    Returns
    -------
    CheckResult
        Passed when every comparison is; the message lists the failed ones, or all of them.
    """
    out: dict[str, float | int | str] = dict(props or {})
    for label, cmp in parts.items():
        out.update(cmp.properties(f"{label}." if label_single or len(parts) > 1 else ""))
    bad = [f"{k}: {c.message}" for k, c in parts.items() if not c.ok]
    msg = "; ".join(bad) if bad else "; ".join(f"{k}: {c.message}" for k, c in parts.items())
    return CheckResult(name, not bad, msg, out)


def run_check(name: str, fn: Callable[[], CheckResult]) -> CheckResult:
    """Run ``fn`` and time it; an unexpected exception is a failed check with its text.

    Parameters
    ----------
    name : str
        Name used if ``fn`` raises.
    fn : callable
        Returns the result.

    Returns
    -------
    CheckResult
        The result, with ``seconds`` set.
    """
    t0 = time.perf_counter()
    try:
        res = fn()
    except VerifyInputError:
        raise
    except Exception as exc:  # noqa: BLE001 - a crashing check is a failed check
        res = CheckResult(
            name, False, f"{type(exc).__name__}: {exc}", details=traceback.format_exc()
        )
    res.seconds = time.perf_counter() - t0
    return res


def _fmt(v: float | int | str) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def write_junit(results: list[CheckResult], path: Path, suite: str = "pamgen verify") -> Path:
    """Write the results as a JUnit XML file (one testcase per check).

    The figures of a check are its testcase's ``<properties>`` and are repeated in its
    ``<system-out>`` (not every CI system shows properties).

    Parameters
    ----------
    results : list of CheckResult
        The checks.
    path : Path
        File to write.
    suite : str
        Name of the test suite.

    Returns
    -------
    Path
        ``path``.
    """
    failures = sum(1 for r in results if r.status == "FAIL")
    skipped = sum(1 for r in results if r.skipped)
    total_time = sum(r.seconds for r in results)
    root = ET.Element(
        "testsuites",
        name=suite,
        tests=str(len(results)),
        failures=str(failures),
        errors="0",
        skipped=str(skipped),
        time=f"{total_time:.3f}",
    )
    ts = ET.SubElement(
        root,
        "testsuite",
        name=suite,
        tests=str(len(results)),
        failures=str(failures),
        errors="0",
        skipped=str(skipped),
        time=f"{total_time:.3f}",
    )
    for r in results:
        group, _, leaf = r.name.rpartition(".")
        tc = ET.SubElement(
            ts,
            "testcase",
            classname=f"pamgen.verify.{group}" if group else "pamgen.verify",
            name=leaf or r.name,
            time=f"{r.seconds:.3f}",
        )
        if r.properties:
            props = ET.SubElement(tc, "properties")
            for k, v in r.properties.items():
                ET.SubElement(props, "property", name=k, value=_fmt(v))
        if r.skipped:
            ET.SubElement(tc, "skipped", message=r.message)
        elif not r.passed:
            fail = ET.SubElement(tc, "failure", message=r.message, type="VerificationFailure")
            fail.text = r.details or r.message
        lines = [r.message, *(f"{k} = {_fmt(v)}" for k, v in r.properties.items())]
        if r.details and r.passed:
            lines.append(r.details)
        ET.SubElement(tc, "system-out").text = "\n".join(lines)
    ET.indent(root)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    return path
