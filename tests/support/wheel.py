"""The project's wheel, built offline, and fresh virtual environments that install it.

The wheel is built from a copy of the working tree (``pip wheel --no-deps --no-build-isolation``:
offline, ~2 s).  A test environment is a fresh virtual environment whose only other path is the
dev environment's site-packages (a plain ``.pth`` line: the editable install's finder there is
not activated), so ``import pamgen`` can only find the wheel while the dependencies are the
pinned ones, and nothing is downloaded.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

from pamgen.core.resources import cache_dir
from tests.support.sil_support import ROOT

#: what the wheel is built from: pyproject.toml, README and the folders of the layout's one rule
#: (``pamgen.X`` lives in ``X/``), read from pyproject.toml's package-dir
SOURCES = (
    "pyproject.toml",
    "README.md",
    *tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-dir"
    ].values(),
)


def build_wheel(work: Path) -> Path:
    """Build the wheel from a copy of the working tree into ``work/dist``; return its path."""
    src = work / "src"
    src.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.so", "*.o")
    for name in SOURCES:
        s = ROOT / name
        if s.is_dir():
            shutil.copytree(s, src / name, ignore=ignore)
        else:
            shutil.copy2(s, src / name)
    cmd = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation"]
    res = subprocess.run(
        [*cmd, "-w", str(work / "dist"), str(src)], capture_output=True, text=True, check=False
    )
    assert res.returncode == 0, res.stdout + res.stderr
    (whl,) = (work / "dist").glob("pamgen-*.whl")
    return whl


def make_venv(env_dir: Path, with_pip: bool = False) -> Path:
    """A fresh virtual environment that sees the dev environment's packages; returns it."""
    args = [sys.executable, "-m", "venv", *([] if with_pip else ["--without-pip"]), str(env_dir)]
    subprocess.run(args, check=True, capture_output=True)
    py = env_dir / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    (site / "_pamgen_test_deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    return env_dir


def install_wheel(env_dir: Path, wheel: Path) -> None:
    """Install ``wheel`` into ``env_dir`` without its dependencies (they come from the .pth)."""
    res = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(env_dir / "bin" / "python"), "install"]
        + ["-q", "--no-deps", "--no-index", str(wheel)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0, res.stdout + res.stderr


def fresh_cache_sharing_objects(root: Path) -> Path:
    """A new cache directory ``root`` whose compiled objects are the test session's.

    Its ``obj/`` is a link to the session's object cache (:mod:`pamgen.codegen.objcache`): an
    object is named by a hash of the compiler, the flags, the source and its headers, so it is
    the compile of the same bytes with the same flags wherever it was made, and the lock of an
    object being compiled is shared too (:mod:`pamgen.core.cache_lock`).  Everything else (the
    derivations, the printed kernels, the linked libraries) starts empty, as for a new user.
    """
    root.mkdir(parents=True, exist_ok=True)
    (root / "obj").symlink_to(cache_dir("obj"), target_is_directory=True)
    return root
