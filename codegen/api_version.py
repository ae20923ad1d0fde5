"""Version of the generated C API (``<PREFIX>_API_VERSION_MAJOR/_MINOR`` in ``<prefix>_types.h``).

The one source of the number: the templates print it, ``MANIFEST.json`` and the generated
``CMakeLists.txt`` record it, ``CHANGELOG.md`` names what each version changed.  Rule: a
change that only adds to the generated API (a new function, status bit, struct member at the
end, macro) bumps the minor version; a change that can break a caller's code or its meaning
(a renamed or removed symbol, a changed signature, struct layout, unit or status-bit value)
bumps the major version and resets the minor.  Every bump gets a CHANGELOG entry.
"""

from __future__ import annotations

#: (major, minor) of the generated C API
API_VERSION: tuple[int, int] = (8, 2)


def api_version_string() -> str:
    """``"MAJOR.MINOR"`` of :data:`API_VERSION`."""
    return f"{API_VERSION[0]}.{API_VERSION[1]}"
