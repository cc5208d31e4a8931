"""Host-side Python package of dualarm-vdc, in subpackages from the bottom up; each imports only from itself
and those before it:

- `core`: where the compiled parts are, the controller's cffi binding, the parameter table, arm models,
  logs and metrics;
- `links`: the fault grammar, the one lockstep loop of the spatial scenario, LCM and CAN;
- `model`: the plants, the Panda, the scenarios and the in-process loops;
- `verify`: the independent numpy reference and the verdicts from the plant's ground truth;
- `jobs`: `make run`, host-in-the-loop over LCM and CAN, figures;
- `sweeps`: batch runs and their sweeps on Dask;
- `target`: the Cortex-M images (processor-in-the-loop, timing, the board's parameter path and store);
- `perf`: timings of this machine and of the plant host;
- `suites`: the robustness suite and the safety cases.

`cli` (the `dualarm-vdc` command) sits on top.
"""

from .core.version import __version__  # noqa: E402,F401  (one version: firmware/include/vdc/vdc_version.h)
