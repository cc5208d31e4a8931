"""Where the package finds its compiled parts and its data.

Two layouts, found the same way by every module:
- an installed wheel: everything the runs need sits in the package's `_native/` directory, put there by
  the wheel's CMake install (the controller and plant libraries, the controller process and the plant host,
  the headers already run through the preprocessor, the lcm-gen Python types, the DBCs and the scenarios);
- a checkout (an editable install, or the tests): the sources are here and `make build` puts the compiled
  parts into build/host (VDC_BUILD_DIR overrides that, as the sanitizer build does).

Commands that build firmware images or write the docs need a checkout (`root()` says so when there is none).
Runs write under `runs/`: the checkout's, or the working directory's when installed from a wheel.
"""
from __future__ import annotations

import importlib.util
import os
import pathlib
import subprocess
import sys

PKG = pathlib.Path(__file__).resolve().parents[1]   # the package: this module is in its core/
NATIVE = PKG / "_native"
_CANDIDATE = PKG.parents[1]
CHECKOUT = _CANDIDATE if (_CANDIDATE / "firmware" / "include" / "vdc" / "vdc.h").is_file() else None
INSTALLED = (NATIVE / "include").is_dir()
ROOT = CHECKOUT if CHECKOUT is not None else pathlib.Path.cwd()   # where the defaults of outputs point
RUNS = ROOT / "runs"


class NoCheckout(RuntimeError):
    pass


def root() -> pathlib.Path:
    """The checkout: firmware sources, targets, docs and tools."""
    if CHECKOUT is None:
        raise NoCheckout("this command builds from the firmware sources or writes the docs: run it in a "
                         "dualarm-vdc checkout (git clone, then `make build`)")
    return CHECKOUT


def native() -> pathlib.Path:
    """The directory of the compiled libraries and programs."""
    if "VDC_BUILD_DIR" in os.environ:
        return pathlib.Path(os.environ["VDC_BUILD_DIR"])
    if INSTALLED:
        return NATIVE
    return root() / "build" / "host"


def compiled(name: str) -> pathlib.Path:
    """A library or program of the build, with a clear error when it is not there."""
    p = native() / name
    if not p.exists():
        raise FileNotFoundError(f"{p} not built: run `make build` in the checkout")
    return p


def data(*parts: str) -> pathlib.Path:
    """A data file: 'scenarios/<name>.toml', 'sweeps/<name>.toml' or 'can/<name>.dbc'."""
    rel = pathlib.Path(*parts)
    if INSTALLED:
        return NATIVE / rel
    top = rel.parts[0]
    base = {"scenarios": root() / "host", "sweeps": root() / "host", "can": root() / "firmware"}[top]
    return base / rel


# the headers the cffi bindings declare, with the preprocessor's arguments (include directories relative
# to the checkout); a wheel ships each one preprocessed as _native/include/<key>.h
HEADERS = {
    "vdc_f": ("firmware/include/vdc/vdc.h", ["-DVDC_CFFI"], ["firmware/include"]),
    "vdc_d": ("firmware/include/vdc/vdc.h", ["-DVDC_CFFI", "-DVDC_REAL_DOUBLE"], ["firmware/include"]),
    "vdc_f3": ("firmware/include/vdc/vdc.h", ["-DVDC_CFFI", "-DVDC_PRESET_PLANAR3"], ["firmware/include"]),
    "vdc_d3": ("firmware/include/vdc/vdc.h", ["-DVDC_CFFI", "-DVDC_PRESET_PLANAR3", "-DVDC_REAL_DOUBLE"],
               ["firmware/include"]),
    "vdc_q3": ("firmware/include/vdc/vdc.h",
               ["-DVDC_CFFI", "-DVDC_PRESET_PLANAR3", "-DVDC_REAL_Q", "-DVDC_QREAL_HOST=1"], ["firmware/include"]),
    "dp_plant": ("host/plant/dp_plant.h", [], []),
    "dp_spatial": ("host/plant/dp_spatial.h", [], ["host/plant"]),
    "dp_sim": ("host/sim/dp_sim.h", [], ["host/plant"]),
}


def preprocess_command(key: str, top: pathlib.Path) -> list[str]:
    header, defs, incs = HEADERS[key]
    return ["cc", "-E", "-P", *defs, *(f"-I{top / i}" for i in incs), str(top / header)]


def cdef(key: str) -> str:
    """The declarations of one header, preprocessed (a wheel's copy, or cc -E on the checkout's header)."""
    shipped = NATIVE / "include" / f"{key}.h"
    if INSTALLED and shipped.is_file():
        return shipped.read_text()
    return subprocess.run(preprocess_command(key, root()), check=True, capture_output=True, text=True).stdout


def lcm_types_package():
    """The lcm-gen Python package `dualarm` (generated into build/lcm/python, or shipped in the wheel),
    imported from its directory by path."""
    if "dualarm" in sys.modules:
        return sys.modules["dualarm"]
    base = NATIVE / "lcm" if INSTALLED else root() / "build" / "lcm" / "python"
    init = base / "dualarm" / "__init__.py"
    if not init.is_file():
        raise FileNotFoundError(f"{init} not generated: run `make build` in the checkout")
    spec = importlib.util.spec_from_file_location("dualarm", init, submodule_search_locations=[str(init.parent)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules["dualarm"] = mod
    spec.loader.exec_module(mod)
    return mod


if __name__ == "__main__":
    # the wheel's build: write every header, preprocessed, into the directory given
    out = pathlib.Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    for k in HEADERS:
        (out / f"{k}.h").write_text(subprocess.run(preprocess_command(k, root()), check=True, capture_output=True,
                                                   text=True).stdout)


def relative(path) -> str:
    """path as a run's JSON records it: relative to the checkout when inside it (so that a kept result names
    no machine's directories), else as given."""
    p = pathlib.Path(path).resolve()
    try:
        return str(p.relative_to(ROOT.resolve()))
    except ValueError:
        return str(path)
