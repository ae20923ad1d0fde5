"""The generated experiments of the reference rig, written once per test worker."""

from __future__ import annotations

import os
from functools import cache
from pathlib import Path

from pamgen.codegen.experiments import write_experiments
from tests.support.sil_support import BUILD, PARAMS_FILE


@cache
def experiments_dir() -> Path:
    """``pamgen experiments`` of params/reference_rig.toml (every default), per xdist worker."""
    out = BUILD / f"experiments-{os.environ.get('PYTEST_XDIST_WORKER', 'main')}"
    write_experiments(PARAMS_FILE, None, out, force=True)
    return out
