"""Simulated datasets, written once and kept: the cache of the tests' and benchmarks' data.

A dataset that the independent plant simulates (:mod:`pamgen.identify.simulated_data`) takes
seconds to minutes; :func:`cached_dataset` writes it into
``pamgen.core.resources.cache_dir(subdir)`` under a key over everything it depends on (its
name, the source of the function that writes it, the experiments' simulation
(``simulated_data.py``), the independent plant's sources and the true rig's file) and returns
the directory; a changed generator or plant writes a new one.
"""

from __future__ import annotations

import hashlib
import inspect
import shutil
from collections.abc import Callable
from pathlib import Path

from pamgen.core.resources import cache_dir, package_dir


def cached_dataset(subdir: str, name: str, write: Callable[[Path], None], truth_file: Path) -> Path:
    """The directory of a simulated dataset, written by ``write(dir)`` on first use.

    Parameters
    ----------
    subdir : str
        Cache subdirectory (``"test_bad_data"``, ``"bench_bad_data"``).
    name : str
        The dataset's name.
    write : callable
        Writes the dataset into the (new) directory it is given.
    truth_file : Path
        The true rig's parameter file the dataset is simulated from.

    Returns
    -------
    Path
        The complete dataset (written into a temporary directory, then renamed).
    """
    h = hashlib.sha256(name.encode())
    h.update(inspect.getsource(write).encode())
    generator = package_dir("pamgen.identify") / "simulated_data.py"
    for f in [generator, *sorted(package_dir("pamgen.sim.rig").glob("*.py")), Path(truth_file)]:
        h.update(f.read_bytes())
    out = cache_dir(subdir) / f"{name}-{h.hexdigest()[:12]}"
    if not (out / "valve.csv").exists():
        tmp = out.with_suffix(".tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        write(tmp)
        tmp.rename(out)
    return out
