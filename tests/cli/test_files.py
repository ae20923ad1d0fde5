"""Files the commands write for the user (pamgen.core.files): complete, with the umask's mode."""

from __future__ import annotations


def test_atomic_files_get_the_umask_mode(tmp_path):
    import os
    import stat

    from pamgen.core.files import write_atomic

    for mask, mode in ((0o022, 0o644), (0o077, 0o600), (0o002, 0o664)):
        old = os.umask(mask)
        try:
            write_atomic(tmp_path / f"f{mask:o}.toml", "x = 1\n")
        finally:
            os.umask(old)
        assert stat.S_IMODE((tmp_path / f"f{mask:o}.toml").stat().st_mode) == mode
