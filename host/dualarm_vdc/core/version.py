"""The version of dualarm-vdc, one value for the package and the controller library.

It is written once, in firmware/include/vdc/vdc_version.h (VDC_VERSION_STRING); the package's metadata takes it
from there (pyproject.toml), the controller library reports it (`vdc_version()`, checked when a build is
loaded: core.lib). Every metrics.json, timing.json and log a run writes carries it (`stamp`).
"""
from __future__ import annotations

import re
from importlib import metadata

from . import paths

_HEADER = "firmware/include/vdc/vdc_version.h"
_PATTERN = re.compile(r'#define\s+VDC_VERSION_STRING\s+"([^"]+)"')


def _from_header() -> str | None:
    if paths.CHECKOUT is None:
        return None
    m = _PATTERN.search((paths.CHECKOUT / _HEADER).read_text())
    return m.group(1) if m else None


def version() -> str:
    """The checkout's header when run from a checkout (so a stale editable install's metadata cannot hide a
    change of it), else the installed package's metadata."""
    v = _from_header()
    if v is not None:
        return v
    try:
        return metadata.version("dualarm-vdc")
    except metadata.PackageNotFoundError:
        return "unknown"


__version__ = version()


def stamp(doc: dict) -> dict:
    """doc with "version" first: what a run's JSON reports."""
    return {"version": __version__, **{k: v for k, v in doc.items() if k != "version"}}
