"""`make firmware` / `make timing`: the Cortex-M images, the agreement of the
target's float code with the host's, and the cost of one control cycle.

  dualarm-vdc timing firmware   generate the replay data, build the images
  dualarm-vdc timing timing     ... run them in QEMU, write build/timing/cortex-m{4,7,3}.json
  dualarm-vdc timing check      ... and fail on disagreement or over budget (make test)
  dualarm-vdc timing budget     ... and write timing_budget.json from this run (5 % margins)

The replay data are the inputs the float controller saw in an in-process run
of the paper's scenario (the first REPLAY_N cycles: free motion and the
first contact). QEMU runs with -icount shift=0,align=off: one instruction
per nanosecond of virtual time, SysTick on the 25 MHz clock, so one tick is
40 instructions (the resolution of every count below).
"""
from __future__ import annotations

import argparse
import json
import pathlib
import re
import subprocess
import sys

import numpy as np

from ..core import logs, qreal, version
from ..model import scenario as S
from ..core.lib import load as load_vdc
from ..core.paths import ROOT
from ..model.sim import Sim

REPLAY_N = 2500
PANDA_N = 2500   # the dual-Panda replay: 2.5 s, free motion and the first contact
# algorithm 5's replay: its own closed loop against the stiff end of the environment map, through the contact and
# the first plateaus (its stiffness estimate learns from 2 s on, its schedules act from then)
ALG5_N = 3500
ALG5_SETS = ["environment.stiffness=150000.0"]
TARGETS = {
    "cortex-m4": {"board": "mps2-an386", "cpu": "cortex-m4", "mhz": 168, "cpi": (1.0, 1.6)},
    "cortex-m7": {"board": "mps2-an500", "cpu": "cortex-m7", "mhz": 480, "cpi": (0.6, 1.2)},
}
BLOCKS = ["check", "kinematics", "filter", "force_separation", "outer_loop", "inner_loop", "reference_arm_a",
          "vdc_arm_a", "reference_arm_b", "vdc_arm_b", "ifc_and_output"]
# the presets of vdc_config.h, each a library build ("f": the default, "f3": the paper's board) and
# the images' PRESET= value; the preset images replay the planar form (the planar3 preset has no other)
PRESETS = {"spatial7": {"variant": "f", "make": ""}, "planar3": {"variant": "f3", "make": "planar3"}}
# The Cortex-M3 with no FPU (mps2-an385), the paper's board (planar3) on the planar3 replay data: the same
# source in software floating point (libgcc's __aeabi_f* routines); each form an image of its own
M3 = {"board": "mps2-an385", "cpu": "cortex-m3", "mhz": 72, "cpi": (1.0, 1.5)}
M3_FORMS = {"softfloat": "cortex-m3-softfloat", "fixed": "cortex-m3-fixed"}
M3_SCALAR = {"softfloat": "float", "fixed": "fixed"}   # the images' SCALAR= (fixed: Q31.32, vdc_qreal.h)
# the fixed-point build's goals on the M3 (docs/fixed-point.md): reported against, not failed on
M3_FIXED_GOALS = {"instructions_per_cycle_mean": 10000, "flash_bytes": 24000, "ram_bytes": 8000,
                  "cheaper_than_softfloat": 3.0}
M3_QBENCH = "cortex-m3-qbench"          # the cost of each Q-format operation (main_qbench.c)
OPS_CYCLES = (20, 120)                  # the soft-float image built on the first 20 and 120 cycles: the calls of
#                                         the cycles between, from QEMU's execution trace, are the law's
# each soft-float routine of libgcc, and the Q-format operation that would stand for it
Q_FOR_FLOAT = {"__aeabi_fmul": "mul", "__aeabi_fadd": "add", "__aeabi_fsub": "add", "__aeabi_fdiv": "div",
               "__aeabi_fcmpeq": "add", "__aeabi_fcmplt": "add", "__aeabi_fcmple": "add", "__aeabi_fcmpgt": "add",
               "__aeabi_fcmpge": "add", "__aeabi_fcmpun": "add", "__aeabi_f2iz": "shift",
               "__aeabi_f2uiz": "shift", "__floatsisf": "shift", "__floatunsisf": "shift"}
Q_INLINE = {"mul": "mul_inline", "add": "add_inline"}   # vdc_q_inline.h's forms, where there is one
FLOAT_INTERNAL = {"__cmpsf2"}           # called by the __aeabi_fcmp* routines themselves: no call of the law's
BUDGET = ROOT / "firmware" / "targets" / "cortex-m" / "timing_budget.json"
OUT = ROOT / "build" / "timing"


def spatial_params(vdc, sc):
    """The same controller with the spatial VDC form (10 parameters per link)."""
    p = S.ctrl_params(vdc, sc, 1)
    c = sc["controller"]
    for k, arm in enumerate(S.arms(sc)):
        lp = p.link[k]
        lp.form = 1  # VDC_FORM_SPATIAL
        S.write_link_theta(vdc, lp, arm.theta_spatial(), c["theta_init_factor"])
    return p


def record_inputs(sc, n: int, algorithm: int = 1, name: str = "replay_source") -> np.ndarray:
    """(n, 41) float32: q[2][7], qd[2][7], wrench[2][6], f_contact of each cycle of the closed loop of `algorithm`."""
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"{name}.lcmlog"
    sim = Sim(sc, algorithm, path, variant="f")
    sim.run(n)
    sim.close()
    st = logs.read(path, channels=["STATE"])["STATE"]
    return np.concatenate([st["q"].reshape(n, 14), st["qd"].reshape(n, 14), st["wrench"].reshape(n, 12),
                           st["f_contact"].reshape(n, 1)], axis=1).astype(np.float32)


def host_outputs(vdc, params, meas: np.ndarray, ntau: int = 3):
    """The host float build on the same inputs: (status (n,), tau bits (n, 2, ntau) uint32)."""
    c = vdc.new("vdc_ctrl_t")
    assert vdc.lib.vdc_ctrl_init(params, c, vdc.ffi.NULL) == 0
    m, o = vdc.new("vdc_meas_t"), vdc.new("vdc_output_t")
    N = vdc.MAX_DOF   # the record holds 7 joints per arm; the arms have 3
    q, qd, w = vdc.arr(m.q, (2, N)), vdc.arr(m.qd, (2, N)), vdc.arr(m.wrench, (2, 6))
    n = len(meas)
    status, tau = np.zeros(n, np.int32), np.zeros((n, 2, ntau), np.float32)
    for k in range(n):
        r = meas[k]
        q[:] = r[:14].reshape(2, 7)[:, :N]
        qd[:] = r[14:28].reshape(2, 7)[:, :N]
        w[:] = r[28:40].reshape(2, 6)
        m.f_contact = float(r[40])
        status[k] = vdc.lib.vdc_ctrl_step(params, c, m, vdc.ffi.NULL, 1e-3, o, vdc.ffi.NULL)
        tau[k] = vdc.arr(o.tau, (2, N))[:, :ntau]
    return status, tau.view(np.uint32)


def host_outputs_q(q3, blob: bytes, meas_raw: np.ndarray, dt_raw: int, ntau: int = 3):
    """The host's fixed-point build (libvdc_q3) on the same raw Q31.32 inputs: (status (n,), tau raw (n, 2, ntau)
    int64)."""
    ffi = q3.ffi
    p = ffi.from_buffer("vdc_ctrl_params_t *", bytearray(blob))
    c = q3.new("vdc_ctrl_t")
    assert q3.lib.vdc_ctrl_init(p, c, ffi.NULL) == 0
    m, o = q3.new("vdc_meas_t"), q3.new("vdc_output_t")
    N = q3.MAX_DOF
    q, qd, w = q3.arr(m.q, (2, N)), q3.arr(m.qd, (2, N)), q3.arr(m.wrench, (2, 6))
    fc = np.frombuffer(ffi.buffer(ffi.addressof(m, "f_contact")), dtype=np.int64)
    dt = ffi.new("vdc_real *", [dt_raw])[0]
    n = len(meas_raw)
    status, tau = np.zeros(n, np.int32), np.zeros((n, 2, ntau), np.int64)
    for k in range(n):
        r = meas_raw[k]
        q[:] = r[:14].reshape(2, 7)[:, :N]
        qd[:] = r[14:28].reshape(2, 7)[:, :N]
        w[:] = r[28:40].reshape(2, 6)
        fc[0] = r[40]
        status[k] = q3.lib.vdc_ctrl_step(p, c, m, ffi.NULL, dt, o, ffi.NULL)
        tau[k] = q3.arr(o.tau, (2, N))[:, :ntau]
    return status, tau


def write_replay_c(meas, blobs, dt, path: pathlib.Path, params_size: int, ntau: int = 3, labels=None,
                   dt_raw: int | None = None):
    """The replay program's data; dt_raw: the fixed-point build's (meas then holds raw Q31.32 integers)."""
    lines = ["/* generated by host/dualarm_vdc/target/timing.py: inputs of an in-process run of the paper's scenario */",
             '#include "replay_data.h"', '#include "vdc/vdc.h"',
             f"typedef char params_size_matches_the_host[(sizeof(vdc_ctrl_params_t) == {params_size}u) ? 1 : -1];"]
    if dt_raw is not None:
        lines.append("const long long replay_meas[REPLAY_N][41] = {")
        for r in meas:
            lines.append("{" + ",".join(f"{int(x)}LL" for x in r) + "},")
    else:
        lines.append("const float replay_meas[REPLAY_N][41] = {")
        for r in meas:
            lines.append("{" + ",".join(f"{float(x)!r}f" if np.isfinite(x) else "0.0f" for x in r) + "},")
    lines.append("};")
    lines.append(f"const unsigned char replay_params[REPLAY_NFORMS][{params_size}] __attribute__((aligned(8))) = {{")
    for b in blobs:
        lines.append("{" + ",".join(str(x) for x in b) + "},")
    lines.append("};")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    (path.parent / "replay_data.h").write_text(
        "#ifndef REPLAY_DATA_H\n#define REPLAY_DATA_H\n"
        f"#define REPLAY_N {len(meas)}\n#define REPLAY_DT {dt!r}f\n#define REPLAY_NFORMS {len(blobs)}\n"
        f"#define REPLAY_NTAU {ntau}\n"
        + ("#define REPLAY_LABELS {" + ", ".join(f'"{x}"' for x in labels) + "}\n" if labels else "")
        + (f"#define REPLAY_DT_RAW {dt_raw}LL\nextern const long long replay_meas[REPLAY_N][41];\n" if dt_raw is not None
           else "extern const float replay_meas[REPLAY_N][41];\n") +
        f"extern const unsigned char replay_params[REPLAY_NFORMS][{params_size}];\n#endif\n")


def firmware(n=REPLAY_N) -> dict:
    """Replay data, host reference outputs, and the images of both targets."""
    sc = S.load()
    vdc = load_vdc("f")
    meas = record_inputs(sc, n)
    params = [S.ctrl_params(vdc, sc, 1), spatial_params(vdc, sc)]
    size = vdc.ffi.sizeof("vdc_ctrl_params_t")
    blobs = [bytes(vdc.ffi.buffer(p)) for p in params]
    write_replay_c(meas, blobs, sc["run"]["dt"], OUT / "replay_data.c", size)
    ref = {}
    for form, p in zip(("planar", "spatial"), params):
        st, bits = host_outputs(vdc, p, meas)
        ref[form] = (st, bits)
    # the planar3 preset: its own parameter layout, the planar form; the host's preset build on the same inputs
    v3 = load_vdc(PRESETS["planar3"]["variant"])
    p3 = S.ctrl_params(v3, sc, 1)
    write_replay_c(meas, [bytes(v3.ffi.buffer(p3))], sc["run"]["dt"], OUT / "planar3" / "replay_data.c",
                   v3.ffi.sizeof("vdc_ctrl_params_t"))
    ref["planar3"] = host_outputs(v3, p3, meas)
    # the fixed-point build (Q31.32) of the planar3 preset: the same recorded inputs, as raw integers (the float32
    # values exactly), its parameters converted from the double planar3 build's; the host's fixed-point library on them
    d3, q3 = load_vdc("d3"), load_vdc("q3")
    blob_q = qreal.to_q(d3, S.ctrl_params(d3, sc, 1), "vdc_ctrl_params_t")
    meas_q = qreal.to_raw(meas.astype(np.float64))
    dt_q = int(qreal.to_raw(sc["run"]["dt"]))
    write_replay_c(meas_q, [blob_q], sc["run"]["dt"], OUT / "planar3-q" / "replay_data.c",
                   q3.ffi.sizeof("vdc_ctrl_params_t"), dt_raw=dt_q)
    ref["planar3q"] = host_outputs_q(q3, blob_q, meas_q, dt_q)
    # the dual-Panda cycle (2 x 7 joints, 6 task rows, the spatial VDC, the posture term) on the inputs of
    # its own closed-loop run, the default build
    from ..model import spatial_run as SR
    scp = SR.load()
    pp = SR.ctrl_params(vdc, scp, 1)
    measp = SR.run(scp, 1, cycles=PANDA_N, variant="f")["inputs"].astype(np.float32)
    write_replay_c(measp, [bytes(vdc.ffi.buffer(pp))], scp["run"]["dt"], OUT / "panda" / "replay_data.c", size,
                   ntau=7, labels=["panda"])
    ref["panda"] = host_outputs(vdc, pp, measp, ntau=7)
    # algorithm 5 (the default build has it, docs/algorithm5.md) on the inputs of its own closed loop
    sc5 = S.load(sets=ALG5_SETS)
    p5 = S.ctrl_params(vdc, sc5, 5)
    meas5 = record_inputs(sc5, ALG5_N, algorithm=5, name="replay_source_alg5")
    write_replay_c(meas5, [bytes(vdc.ffi.buffer(p5))], sc5["run"]["dt"], OUT / "alg5" / "replay_data.c", size,
                   labels=["alg5"])
    ref["alg5"] = host_outputs(vdc, p5, meas5)
    np.savez(OUT / "host_reference.npz", **{f"{f}_status": v[0] for f, v in ref.items()},
             **{f"{f}_tau": v[1] for f, v in ref.items()})
    for name, t in TARGETS.items():
        for suffix, contract in (("", "off"), ("-fma", "fast")):
            r = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware" / "targets" / "cortex-m"),
                                f"BOARD={t['board']}", f"OUT={ROOT / 'build' / 'fw' / (name + suffix)}",
                                f"DATA={OUT / 'replay_data.c'}", f"CONTRACT={contract}",
                                str(ROOT / "build" / "fw" / (name + suffix) / "replay.elf")
                                if suffix else "all"], capture_output=True, text=True)
            if r.returncode != 0:
                raise SystemExit(f"building the {name}{suffix} image failed:\n{r.stdout}{r.stderr}")
        build_replay_image(name, t, "panda")
        build_replay_image(name, t, "alg5")
        build_replay_image(name, t, "planar3", f"PRESET={PRESETS['planar3']['make']}")
    m3 = [(img, OUT / ("planar3-q" if M3_SCALAR[form] == "fixed" else "planar3") / "replay_data.c", "all",
           M3_SCALAR[form]) for form, img in M3_FORMS.items()]
    for n in OPS_CYCLES:   # the planar3 data's first n cycles, for the count of the law's float calls
        write_replay_c(meas[:n], [bytes(v3.ffi.buffer(p3))], sc["run"]["dt"], OUT / f"planar3-{n}" / "replay_data.c",
                       v3.ffi.sizeof("vdc_ctrl_params_t"))
        m3.append((f"cortex-m3-ops{n}", OUT / f"planar3-{n}" / "replay_data.c", "all", "float"))
    m3.append((M3_QBENCH, OUT / "planar3" / "replay_data.c", "qbench", "float"))
    for img, data, goal, scalar in m3:
        r = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware" / "targets" / "cortex-m"), f"BOARD={M3['board']}",
                            f"OUT={ROOT / 'build' / 'fw' / img}", f"DATA={data}", f"SCALAR={scalar}",
                            f"PRESET={PRESETS['planar3']['make']}", goal], capture_output=True, text=True)
        if r.returncode != 0:
            raise SystemExit(f"building the {img} image failed:\n{r.stdout}{r.stderr}")
    return ref


def build_replay_image(name: str, t: dict, variant: str, *make_args: str) -> None:
    """The replay image NAME-VARIANT of a target (build/fw/NAME-VARIANT/replay.elf) on its own replay data
    (OUT/VARIANT/replay_data.c), with make_args for its build."""
    out = ROOT / "build" / "fw" / f"{name}-{variant}"
    r = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware" / "targets" / "cortex-m"), f"BOARD={t['board']}",
                        f"OUT={out}", f"DATA={OUT / variant / 'replay_data.c'}", *make_args, str(out / "replay.elf")],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"building the {name}-{variant} image failed:\n{r.stdout}{r.stderr}")


def qemu(name: str, image: str, trace: pathlib.Path | None = None) -> str:
    """The image's console; trace: QEMU's execution trace (-d exec,nochain: one line per block run) into it.
    name: a target's image (TARGET or TARGET-VARIANT), or one of the Cortex-M3's."""
    t = M3 if name.startswith("cortex-m3") else next(
        v for k, v in TARGETS.items() if name == k or name.startswith(k + "-"))
    cmd = ["qemu-system-arm", "-M", t["board"], "-cpu", t["cpu"], "-nographic", "-monitor", "none",
           "-serial", "none", "-semihosting-config", "enable=on,target=native", "-icount", "shift=0,align=off",
           "-kernel", str(ROOT / "build" / "fw" / name / image)]
    if trace is not None:
        cmd += ["-d", "exec,nochain", "-D", str(trace)]
    # the semihosting console goes to QEMU's stdout or stderr depending on the version: read both
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=600)
    if r.returncode != 0 or "\nEND" not in r.stdout:
        raise SystemExit(f"{name} {image}: QEMU exited {r.returncode}\n{r.stdout[-2000:]}")
    return r.stdout


def parse_taus(out: str) -> list:
    """The torque fields of every cycle line of an image's console, as integers."""
    return [[int(x, 16) for x in ln.split()[2:-1]] for ln in out.splitlines() if ln.startswith("C ")]


def parse(out: str) -> dict:
    res = {"forms": {}}
    form = None
    for line in out.splitlines():
        f = line.split()
        if not f:
            continue
        if f[0] == "FORM":
            form = f[1]
            res["forms"][form] = {"status": [], "tau": [], "ticks": [], "prof": {}}
        elif f[0] == "C":
            d = res["forms"][form]
            d["status"].append(np.int32(np.uint32(int(f[1], 16))))
            d["tau"].append([int(x, 16) for x in f[2:-1]])   # 2 x 3 joints, or 2 x 7 (the dual-Panda data)
            d["ticks"].append(int(f[-1]))
        elif f[0] == "PROF":
            res["forms"][form]["prof"][int(f[1])] = int(f[2])
        elif f[0] == "PRESET":
            res["PRESET"] = f[1]
        elif f[0] in ("STACK", "RAM_CTRL", "CYCLES", "INSNS_PER_TICK", "PERSIST_OK", "PERSIST_SLOT_BYTES"):
            res[f[0]] = int(f[1])
    return res


def linked_library(name: str) -> dict:
    """The library's sections the linker kept in replay.elf (its map: --gc-sections drops what the image never
    calls): flash (.text, .rodata, .data) and static RAM (.bss) in bytes."""
    txt = (ROOT / "build" / "fw" / name / "replay.map").read_text().split("Linker script and memory map", 1)[1]
    flash = ram = 0
    prev = None
    for ln in txt.splitlines():
        m = re.match(r"^ (\.\S+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+\.o)$", ln)
        if m and "/lib/" in m.group(4):
            sec = m.group(1) or prev or ""
            if sec.startswith((".text", ".rodata", ".data")):
                flash += int(m.group(3), 16)
            elif sec.startswith((".bss", "COMMON")):
                ram += int(m.group(3), 16)
        s = re.match(r"^ (\.\S+)\s*$", ln)   # a long section name stands alone, its figures on the next line
        prev = s.group(1) if s else (None if ln.strip() else prev)
    return {"flash": flash, "bss": ram}


def size_of(name: str) -> dict:
    rows = (ROOT / "build" / "fw" / name / "lib.size").read_text().splitlines()[1:]
    text = sum(int(r.split()[0]) for r in rows)
    data = sum(int(r.split()[1]) for r in rows)
    bss = sum(int(r.split()[2]) for r in rows)
    mem = (ROOT / "build" / "fw" / name / "replay.memory").read_text()
    return {"text": text, "data": data, "bss": bss, "image_memory_usage": mem.strip()}


def inputs() -> list[pathlib.Path]:
    """What build/timing/*.json is made of: the controller, the images' programs, this module, the scenario."""
    fw = ROOT / "firmware"
    out = [p for d in (fw / "src", fw / "include", fw / "targets" / "cortex-m", fw / "targets" / "common")
           for p in d.rglob("*") if p.is_file()]
    return out + [pathlib.Path(__file__), ROOT / "host" / "scenarios" / "paper.toml",
                  ROOT / "host" / "scenarios" / "dual_panda.toml", pathlib.Path(__file__).parents[1] / "model" / "spatial_run.py"]


def stale(path: pathlib.Path) -> list[pathlib.Path]:
    """The inputs changed after `path` was written (all of them if it does not exist): a result to remake,
    not to check (a test that read an earlier run's JSON checked nothing)."""
    if not path.exists():
        return inputs()
    t = path.stat().st_mtime
    return [p for p in inputs() if p.stat().st_mtime > t]


def form_doc(t: dict, main: dict, prof: dict, fma: dict | None, form: str, ref_np, per_tick: int,
             ref: str | None = None) -> dict:
    """One VDC form replayed on one target: its cost per cycle and per block, its time at the part's clock,
    its agreement with the host's float build (ref: the host reference's name, default the form's), and the
    same code built with -ffp-contract=fast (fma; None: not built)."""
    d = main["forms"][form]
    ref = ref or form
    ins = np.array(d["ticks"]) * per_tick
    host_tau = ref_np[f"{ref}_tau"]
    if host_tau.dtype == np.int64:   # the fixed-point build: raw Q31.32 torques
        tau = np.array(d["tau"], dtype=np.uint64).reshape(-1, 2, 3).view(np.int64)
        err = np.abs(qreal.from_raw(tau) - qreal.from_raw(host_tau))
    else:
        tau = np.array(d["tau"], dtype=np.uint32).reshape(-1, 2, 3)
        err = np.abs(tau.view(np.float32).astype(float) - host_tau.view(np.float32).astype(float))
    n = len(prof["forms"][form]["prof"])
    blocks = {BLOCKS[i - 1]: round(prof["forms"][form]["prof"][i] * per_tick / main["CYCLES"], 1)
              for i in range(1, n + 1)}
    lo, hi = t["cpi"]
    mean = float(ins.mean())
    doc = {
        "instructions_per_cycle_mean": round(mean, 1),
        "instructions_per_cycle_max": int(ins.max()),
        "instructions_per_cycle_min": int(ins.min()),
        "per_block_instructions_mean": blocks,
        "per_block_note": "from the VDC_PROFILE image; each mark costs a few instructions, charged to no block",
        "us_per_cycle_at_mhz": {"mhz": t["mhz"], "cpi_range": [lo, hi],
                                "mean_us": [round(mean * lo / t["mhz"], 2), round(mean * hi / t["mhz"], 2)],
                                "max_us": [round(ins.max() * lo / t["mhz"], 2), round(ins.max() * hi / t["mhz"], 2)]},
        "max_abs_error_vs_host": float(err.max()),
        "bit_identical_cycles": int(np.all(tau == host_tau, axis=(1, 2)).sum()),
        "status_matches_host": bool(np.array_equal(np.array(d["status"]), ref_np[f"{ref}_status"])),
    }
    if fma is not None:
        tf = np.array(fma["forms"][form]["tau"], dtype=np.uint32).reshape(-1, 2, 3).view(np.float32).astype(float)
        doc["fp_contract_fast"] = {
            "max_abs_error_vs_host": float(np.abs(tf - host_tau.view(np.float32).astype(float)).max()),
            "instructions_per_cycle_mean": round(float(np.array(fma["forms"][form]["ticks"]).mean() * per_tick), 1),
            "note": "the same code with -ffp-contract=fast (VFMA): not bit-identical; the difference is "
                    "rounding carried by the adaptation and the integrators"}
    return doc


FLOAT_CALL = re.compile(r"\bbl\s+[0-9a-f]+\s+<(__aeabi_[fd]\w*|__(?:add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|un)[sd]f\d\w*|"
                        r"__(?:fix|float)\w*[sd]f\w*|__extendsfdf2|__truncdfsf2)>")
VFP_OP = re.compile(r"^\s*[0-9a-f]+:\s+(?:[0-9a-f]{4}\s?){1,2}\s+(v[a-z]+|fmrx|fmxr|fldmia\w*|fstmia\w*)(?:\.\S+)?\s")


def float_in_image(img) -> dict:
    """What of floating point the linked image holds, from its disassembly (arm-none-eabi-objdump -d): the call
    sites of libgcc's software floating point (__aeabi_f*, __aeabi_d*, __addsf3, ...) and the VFP instructions.
    A core with no FPU runs no VFP instruction; a fixed-point image has neither. img: an image's name (its
    build/fw/IMG/replay.elf) or the path of an ELF file."""
    elf = img if isinstance(img, pathlib.Path) else ROOT / "build" / "fw" / img / "replay.elf"
    dis = subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True, text=True, check=True).stdout
    calls: dict[str, int] = {}
    vfp = 0
    for ln in dis.splitlines():
        m = FLOAT_CALL.search(ln)
        if m:
            calls[m.group(1)] = calls.get(m.group(1), 0) + 1
        elif VFP_OP.match(ln):
            vfp += 1
    return {"soft_float_call_sites": sum(calls.values()), "soft_float_routines": dict(sorted(calls.items())),
            "vfp_instructions": vfp}


def float_calls(img: str) -> dict:
    """The calls of libgcc's soft-float routines in one run of an image: the entries of each routine's first
    block in QEMU's execution trace (one name per address: __aeabi_fadd for __addsf3, ...)."""
    elf = ROOT / "build" / "fw" / img / "replay.elf"
    names: dict[int, str] = {}
    for ln in subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout.splitlines():
        f = ln.split()
        if len(f) == 3 and f[1] in "Tt" and FLOAT_CALL.search(f"bl 0 <{f[2]}>"):
            a = int(f[0], 16) & ~1
            if a not in names or f[2].startswith("__aeabi"):
                names[a] = f[2]
    trace = ROOT / "build" / "fw" / img / "exec.trace"
    qemu(img, "replay.elf", trace)
    calls: dict[str, int] = {}
    pat = re.compile(r"^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/")
    with open(trace) as f:
        for ln in f:
            m = pat.match(ln)
            if m:
                name = names.get(int(m.group(1), 16))
                if name is not None:
                    calls[name] = calls.get(name, 0) + 1
    trace.unlink()
    return calls


def q_costs() -> dict:
    """Instructions per call of each Q-format operation on the M3 (main_qbench.c), from the image's console."""
    out = {}
    for ln in qemu(M3_QBENCH, "qbench.elf").splitlines():
        f = ln.split()
        if len(f) == 3 and f[0] == "QOP":
            out[f[1]] = int(f[2])
    return out


def m3_doc(ref_np) -> dict:
    """The Cortex-M3 (no FPU) images of the paper's board (planar3), one per form, each replaying the planar3
    data: cost per cycle and per stage, agreement with the host's float build, size, and the floating point the
    image holds."""
    forms, img_out = {}, {}
    for form, img in M3_FORMS.items():
        img_out[img] = qemu(img, "replay.elf")
        main = parse(img_out[img])
        prof = parse(qemu(img, "replay_prof.elf"))
        per_tick = main["INSNS_PER_TICK"]
        d = form_doc(M3, main, prof, None, "planar", ref_np, per_tick,
                     ref="planar3q" if M3_SCALAR[form] == "fixed" else "planar3")
        lk = linked_library(img)
        d.update({"preset_reported_by_image": main.get("PRESET"), "cycles": int(len(main["forms"]["planar"]["tau"])),
                  "flash_bytes": lk["flash"], "ram_bytes": lk["bss"] + main["RAM_CTRL"], "stack_bytes": main["STACK"],
                  "image_memory_usage": (ROOT / "build" / "fw" / img / "replay.memory").read_text().strip(),
                  "float_in_image": float_in_image(img)})
        forms[form] = d
    lo, hi = (float_calls(f"cortex-m3-ops{n}") for n in OPS_CYCLES)
    per = {k: round((hi.get(k, 0) - lo.get(k, 0)) / (OPS_CYCLES[1] - OPS_CYCLES[0]), 1) for k in sorted(set(lo) | set(hi))}
    per = {k: v for k, v in per.items() if v > 0 and k not in FLOAT_INTERNAL}
    costs = q_costs()
    as_calls = sum(n * costs[Q_FOR_FLOAT[k]] for k, n in per.items() if k in Q_FOR_FLOAT)
    as_inline = sum(n * costs[Q_INLINE.get(Q_FOR_FLOAT[k], Q_FOR_FLOAT[k])] for k, n in per.items() if k in Q_FOR_FLOAT)
    # the fixed-point image against the float build on the same recorded inputs (open loop: the arithmetic's
    # difference alone), and against its goals
    fx, sf = forms["fixed"], forms["softfloat"]
    fxt = qreal.from_raw(np.array(parse_taus(img_out[M3_FORMS["fixed"]]), dtype=np.uint64).view(np.int64).reshape(-1, 2, 3))
    flt = ref_np["planar3_tau"].view(np.float32).astype(float)
    fx["vs_float_build"] = {"max_abs_difference_Nm": float(np.abs(fxt - flt).max()),
                            "rms_difference_Nm": float(np.sqrt(np.mean((fxt - flt) ** 2))),
                            "note": "the torques of the host's float build on the same recorded inputs (open loop)"}
    fx["softfloat_over_fixed"] = round(sf["instructions_per_cycle_mean"] / fx["instructions_per_cycle_mean"], 2)
    fx["goals"] = {**M3_FIXED_GOALS, "met": {
        "instructions_per_cycle_mean": fx["instructions_per_cycle_mean"] <= M3_FIXED_GOALS["instructions_per_cycle_mean"],
        "flash_bytes": fx["flash_bytes"] <= M3_FIXED_GOALS["flash_bytes"],
        "ram_bytes": fx["ram_bytes"] <= M3_FIXED_GOALS["ram_bytes"],
        "cheaper_than_softfloat": fx["softfloat_over_fixed"] >= M3_FIXED_GOALS["cheaper_than_softfloat"]}}
    forms["softfloat"]["float_calls_per_cycle"] = per
    forms["softfloat"]["float_calls_note"] = (f"calls of each soft-float routine per cycle, from QEMU's execution trace "
                                              f"of the planar3 replay's cycles {OPS_CYCLES[0]} to {OPS_CYCLES[1]}")
    return {"target": "cortex-m3", "board": M3["board"], "preset": "planar3",
            "qemu": "-icount shift=0,align=off (1 instruction = 1 ns)", "cycles_replayed": REPLAY_N,
            "forms": forms,
            "q_operations_instructions_per_call": costs,
            "q_operation_for_float_routine": {k: Q_FOR_FLOAT[k] for k in per if k in Q_FOR_FLOAT},
            "float_calls_unmapped": sorted(k for k in per if k not in Q_FOR_FLOAT),
            "float_calls_as_q_calls_instructions_per_cycle": round(as_calls, 1),
            "float_calls_as_inline_q_instructions_per_cycle": round(as_inline, 1),
            "float_calls_as_q_calls_note": ("the cycle's soft-float calls, each replaced by a call of its Q-format "
                                            "operation at the cost measured for it (a comparison as an add, a "
                                            "conversion as a shift): the operations' cost alone, without the law's "
                                            "loads, stores and control; _inline: the multiplies and adds "
                                            "in vdc_q_inline.h's form, the rest as calls"),
            "note": ("softfloat: the float source compiled for a core with no FPU (-mcpu=cortex-m3 -mfloat-abi=soft), "
                     "every float operation a call into libgcc; flash and RAM count the library's sections only (the "
                     "image's total, libgcc's routines with it, is image_memory_usage)")}


def check_m3(doc: dict) -> list[str]:
    """The M3 images: each form bit for bit the host's build of its scalar (float, or fixed point), the preset it
    says, no VFP instruction; the fixed-point image no soft-float call either."""
    bad = []
    fx = doc["forms"].get("fixed")
    if fx is not None and fx["float_in_image"]["soft_float_call_sites"]:
        bad.append(f"cortex-m3 fixed: {fx['float_in_image']['soft_float_call_sites']} soft-float call sites in the "
                   f"fixed-point image ({', '.join(fx['float_in_image']['soft_float_routines'])})")
    for form, d in doc["forms"].items():
        if d["bit_identical_cycles"] != d["cycles"] or not d["status_matches_host"]:
            bad.append(f"cortex-m3 {form}: {d['cycles'] - d['bit_identical_cycles']} cycles differ from the host")
        if d["preset_reported_by_image"] != doc["preset"]:
            bad.append(f"cortex-m3 {form}: the image says it is {d['preset_reported_by_image']}")
        if d["float_in_image"]["vfp_instructions"]:
            bad.append(f"cortex-m3 {form}: {d['float_in_image']['vfp_instructions']} VFP instructions in an image for "
                       "a core with no FPU")
    return bad


def preset_doc(res: dict, img: str, per_tick: int, ref_np) -> dict:
    """One preset's image replaying the planar form: flash and static RAM from the linked image, its cost and
    its agreement with the host's default float build."""
    lk = linked_library(img)
    d = res["forms"]["planar"]
    ins = np.array(d["ticks"]) * per_tick
    tau = np.array(d["tau"], dtype=np.uint32).reshape(-1, 2, 3)
    return {
        "preset_reported_by_image": res.get("PRESET"),
        "flash_bytes": lk["flash"],
        "ram_bytes": lk["bss"] + res["RAM_CTRL"],
        "ram_ctrl_bytes": res["RAM_CTRL"],
        "stack_bytes": res["STACK"],
        "instructions_per_cycle_mean": round(float(ins.mean()), 1),
        "cycles": int(len(tau)),
        "bit_identical_cycles_vs_host": int(np.all(tau == ref_np["planar_tau"], axis=(1, 2)).sum()),
        "status_matches_host": bool(np.array_equal(np.array(d["status"]), ref_np["planar_status"])),
        "persist_selftest_ok": bool(res.get("PERSIST_OK") == 1),
    }


def dual_panda_doc(name: str, t: dict, per_tick: int, ref_np) -> dict:
    """Two Pandas (2 x 7 joints, 6 task rows) in the spatial form, the default build."""
    pd = parse(qemu(name + "-panda", "replay.elf"))["forms"]["panda"]
    ins = np.array(pd["ticks"]) * per_tick
    tau = np.array(pd["tau"], dtype=np.uint32).reshape(-1, 2, 7)
    lo, hi = t["cpi"]
    return {
        "instructions_per_cycle_mean": round(float(ins.mean()), 1),
        "instructions_per_cycle_max": int(ins.max()),
        "us_per_cycle_at_mhz": {"mhz": t["mhz"], "cpi_range": [lo, hi],
                                "mean_us": [round(ins.mean() * lo / t["mhz"], 2), round(ins.mean() * hi / t["mhz"], 2)]},
        "cycles": int(len(tau)),
        "bit_identical_cycles_vs_host": int(np.all(tau == ref_np["panda_tau"], axis=(1, 2)).sum()),
        "status_matches_host": bool(np.array_equal(np.array(pd["status"]), ref_np["panda_status"])),
        "note": "host/scenarios/dual_panda.toml, algorithm 1: the first cycles of its closed loop (free motion, "
                "then contact at 2 s) replayed through the default build; compared with the host's float build",
    }


def alg5_doc(name: str, t: dict, per_tick: int, ref_np) -> dict:
    """Algorithm 5 (docs/algorithm5.md) in the planar form, the default build, on its own closed loop's inputs."""
    d = parse(qemu(name + "-alg5", "replay.elf"))["forms"]["alg5"]
    ins = np.array(d["ticks"]) * per_tick
    tau = np.array(d["tau"], dtype=np.uint32).reshape(-1, 2, 3)
    return {
        "instructions_per_cycle_mean": round(float(ins.mean()), 1),
        "instructions_per_cycle_max": int(ins.max()),
        "cycles": int(len(tau)),
        "bit_identical_cycles_vs_host": int(np.all(tau == ref_np["alg5_tau"], axis=(1, 2)).sum()),
        "status_matches_host": bool(np.array_equal(np.array(d["status"]), ref_np["alg5_status"])),
        "note": f"algorithm 5 with {', '.join(ALG5_SETS)}: the first {ALG5_N} cycles of its closed loop (free motion, "
                "the contact, the estimate learning and the schedules acting) replayed through the default build; "
                "compared with the host's float build",
    }


def timing(ref=None) -> dict:
    """Every target's replay images in QEMU: OUT/<target>.json each, and all of them returned."""
    if ref is None:
        ref = firmware()
    ref_np = np.load(OUT / "host_reference.npz")
    results = {}
    for name, t in TARGETS.items():
        main = parse(qemu(name, "replay.elf"))
        prof = parse(qemu(name, "replay_prof.elf"))
        fma = parse(qemu(name + "-fma", "replay.elf"))
        per_tick = main["INSNS_PER_TICK"]
        sz = size_of(name)
        doc = {"target": name, "board": t["board"], "qemu": "-icount shift=0,align=off (1 instruction = 1 ns)",
               "resolution_instructions": per_tick, "cycles_replayed": main["CYCLES"],
               "fp_contract": "off (host and target)",
               "forms": {form: form_doc(t, main, prof, fma, form, ref_np, per_tick) for form in ("planar", "spatial")}}
        doc.update({
            # the planar form is the scenario's: its figures are the headline ones
            "instructions_per_cycle_mean": doc["forms"]["planar"]["instructions_per_cycle_mean"],
            "instructions_per_cycle_max": doc["forms"]["planar"]["instructions_per_cycle_max"],
            "per_block": doc["forms"]["planar"]["per_block_instructions_mean"],
            "max_abs_error_vs_host": max(doc["forms"][f]["max_abs_error_vs_host"] for f in doc["forms"]),
            # the default build's objects as a whole (before the linker drops what is never called)
            "objects_flash_bytes": sz["text"] + sz["data"],
            "objects_ram_bytes": sz["data"] + sz["bss"] + main["RAM_CTRL"],
            "ram_note": "the library's static data plus one vdc_ctrl_params_t, vdc_ctrl_t and vdc_output_t",
            "stack_bytes": main["STACK"],
            "stack_note": "high-water mark of the painted stack over the whole program (the cycle is its deepest call)",
            "image_memory_usage": sz["image_memory_usage"],
            # the A/B store's slots on a RAM-backed page (erased, torn, restored, both whole)
            "persist_selftest_ok": bool(main.get("PERSIST_OK") == 1),
            "persist_slot_bytes": main.get("PERSIST_SLOT_BYTES"),
        })
        # the presets, each replaying the planar form
        p3 = parse(qemu(name + "-planar3", "replay.elf"))
        doc["presets"] = {"spatial7": preset_doc(main, name, per_tick, ref_np),
                          "planar3": preset_doc(p3, name + "-planar3", per_tick, ref_np)}
        doc["presets_note"] = ("flash: the library's sections kept in the linked replay image (--gc-sections); RAM: its "
                               "static data plus one vdc_ctrl_params_t, vdc_ctrl_t and vdc_output_t; both presets replay "
                               "the planar form, compared with the host's default float build")
        # the output: flash_bytes and ram_bytes are the planar preset's (the paper's board)
        doc["flash_bytes"] = doc["presets"]["planar3"]["flash_bytes"]
        doc["ram_bytes"] = doc["presets"]["planar3"]["ram_bytes"]
        doc["flash_ram_preset"] = "planar3"
        doc["host_preset_builds_agree"] = bool(np.array_equal(ref_np["planar3_tau"], ref_np["planar_tau"]) and
                                               np.array_equal(ref_np["planar3_status"], ref_np["planar_status"]))
        doc["dual_panda"] = dual_panda_doc(name, t, per_tick, ref_np)
        doc["algorithm_5"] = alg5_doc(name, t, per_tick, ref_np)
        (OUT / f"{name}.json").write_text(json.dumps(version.stamp(doc), indent=2) + "\n")
        results[name] = doc
    m3 = m3_doc(ref_np)
    (OUT / "cortex-m3.json").write_text(json.dumps(version.stamp(m3), indent=2) + "\n")
    results["cortex-m3"] = m3
    return results


def check(results) -> int:
    budget = json.loads(BUDGET.read_text())
    bad = check_m3(results["cortex-m3"]) if "cortex-m3" in results else []
    m3 = results.get("cortex-m3")
    results = {k: v for k, v in results.items() if k in TARGETS}
    for name, doc in results.items():
        for form, d in doc["forms"].items():
            lim = budget[name][form]
            if d["instructions_per_cycle_mean"] > lim["instructions_per_cycle_mean"]:
                bad.append(f"{name} {form}: {d['instructions_per_cycle_mean']} instructions per cycle > budget "
                           f"{lim['instructions_per_cycle_mean']}")
            if d["max_abs_error_vs_host"] > budget[name]["max_abs_error_vs_host"] or not d["status_matches_host"]:
                bad.append(f"{name} {form}: disagrees with the host ({d['max_abs_error_vs_host']} N m)")
            for blk, lim_b in lim.get("per_stage_instructions_mean", {}).items():
                got = d["per_block_instructions_mean"].get(blk)
                if got is None or got > lim_b:
                    bad.append(f"{name} {form}: stage {blk}: {got} instructions > budget {lim_b}")
        if not doc.get("persist_selftest_ok", False):
            bad.append(f"{name}: the A/B store's self-test on the RAM-backed page failed")
        if doc["stack_bytes"] > budget[name]["stack_bytes"]:
            bad.append(f"{name}: stack {doc['stack_bytes']} > budget {budget[name]['stack_bytes']}")
        dp = doc.get("dual_panda")
        if dp is not None:
            if dp["bit_identical_cycles_vs_host"] != dp["cycles"] or not dp["status_matches_host"]:
                bad.append(f"{name} dual_panda: {dp['cycles'] - dp['bit_identical_cycles_vs_host']} cycles differ from the host")
            lim = budget[name].get("dual_panda", {}).get("instructions_per_cycle_mean")
            if lim is not None and dp["instructions_per_cycle_mean"] > lim:
                bad.append(f"{name} dual_panda: {dp['instructions_per_cycle_mean']} instructions per cycle > budget {lim}")
        a5 = doc.get("algorithm_5")
        if a5 is not None and (a5["bit_identical_cycles_vs_host"] != a5["cycles"] or not a5["status_matches_host"]):
            bad.append(f"{name} algorithm_5: {a5['cycles'] - a5['bit_identical_cycles_vs_host']} cycles differ from "
                       "the host")
        if not doc["host_preset_builds_agree"]:
            bad.append(f"{name}: the host's planar3 build disagrees with its default build")
        for pname, d in doc["presets"].items():
            if d["preset_reported_by_image"] != pname:
                bad.append(f"{name} {pname}: the image says it is {d['preset_reported_by_image']}")
            if d["bit_identical_cycles_vs_host"] != d["cycles"] or not d["status_matches_host"]:
                bad.append(f"{name} {pname}: {d['cycles'] - d['bit_identical_cycles_vs_host']} cycles differ from the host")
            if not d["persist_selftest_ok"]:
                bad.append(f"{name} {pname}: the A/B store's self-test failed")
            for key in ("flash_bytes", "ram_bytes", "stack_bytes", "instructions_per_cycle_mean"):
                lim = budget[name].get("presets", {}).get(pname, {}).get(key)
                if lim is not None and d[key] > lim:
                    bad.append(f"{name} {pname}: {key} {d[key]} > budget {lim}")
    for name, doc in results.items():
        for form, d in doc["forms"].items():
            print(f"{name:9s} {form:7s}: {d['instructions_per_cycle_mean']:9.1f} instructions/cycle mean, "
                  f"max {d['instructions_per_cycle_max']}, {d['us_per_cycle_at_mhz']['mean_us'][0]}-"
                  f"{d['us_per_cycle_at_mhz']['mean_us'][1]} us at {d['us_per_cycle_at_mhz']['mhz']} MHz; "
                  f"vs host: max {d['max_abs_error_vs_host']:.3g} N m, {d['bit_identical_cycles']} bit-identical cycles")
        print(f"{name:9s} default build's objects: flash {doc['objects_flash_bytes']} B, RAM {doc['objects_ram_bytes']} B, "
              f"stack {doc['stack_bytes']} B")
        if "dual_panda" in doc:
            dp = doc["dual_panda"]
            print(f"{name:9s} dual Panda (2 x 7, spatial): {dp['instructions_per_cycle_mean']:.1f} instructions/cycle mean, "
                  f"max {dp['instructions_per_cycle_max']}, {dp['bit_identical_cycles_vs_host']}/{dp['cycles']} cycles "
                  f"bit-identical with the host")
        if "algorithm_5" in doc:
            a5 = doc["algorithm_5"]
            print(f"{name:9s} algorithm 5 (planar): {a5['instructions_per_cycle_mean']:.1f} instructions/cycle mean, "
                  f"{a5['bit_identical_cycles_vs_host']}/{a5['cycles']} cycles bit-identical with the host")
        for pname, d in doc["presets"].items():
            print(f"{name:9s} preset {pname:8s}: flash {d['flash_bytes']} B (linked), RAM {d['ram_bytes']} B, stack "
                  f"{d['stack_bytes']} B, {d['instructions_per_cycle_mean']} instructions/cycle (planar form), "
                  f"{d['bit_identical_cycles_vs_host']}/{d['cycles']} cycles bit-identical with the host")
    if m3 is not None:
        for form, d in m3["forms"].items():
            fl = d["float_in_image"]
            print(f"cortex-m3 {form:9s}: {d['instructions_per_cycle_mean']:9.1f} instructions/cycle mean, max "
                  f"{d['instructions_per_cycle_max']}; {d['bit_identical_cycles']}/{d['cycles']} cycles bit-identical "
                  f"with the host; library flash {d['flash_bytes']} B, RAM {d['ram_bytes']} B; "
                  f"{fl['soft_float_call_sites']} soft-float call sites, {fl['vfp_instructions']} VFP instructions")
    # the M4F objects must contain no double-precision code
    objs = sorted(str(p) for p in (ROOT / "build" / "fw" / "cortex-m4" / "lib").glob("*.o"))
    r = subprocess.run([str(ROOT / "tools" / "check_firmware_float.sh"), "--scan", *objs], capture_output=True, text=True)
    if r.returncode != 0:
        bad.append("cortex-m4: double-precision code in the image's objects: " + r.stderr.strip())
    else:
        print(f"cortex-m4 objects ({len(objs)}): no double-precision code")
    for b in bad:
        print("FAIL:", b, file=sys.stderr)
    return 1 if bad else 0


def write_budget(results, margin: float = 0.05, stage_floor: int = 40) -> dict:
    """timing_budget.json from a run: the cycle's mean and each stage's with `margin` on top, a stage
    at least `stage_floor` instructions over its cost (one SysTick tick of resolution); the stack with 15 %."""
    old = json.loads(BUDGET.read_text())
    out = {"_about": old["_about"]}
    for name, doc in ((k, v) for k, v in results.items() if k in TARGETS):
        t = {}
        for form, d in doc["forms"].items():
            t[form] = {"instructions_per_cycle_mean": int(round(d["instructions_per_cycle_mean"] * (1 + margin), -1)),
                       "per_stage_instructions_mean": {
                           b: int(round(max(v * (1 + margin), v + stage_floor))) for b, v in d["per_block_instructions_mean"].items()}}
        t["stack_bytes"] = int(round(doc["stack_bytes"] * 1.15, -2))
        t["presets"] = {pn: {"flash_bytes": int(round(d["flash_bytes"] * (1 + margin), -2)),
                             "ram_bytes": int(round(d["ram_bytes"] * (1 + margin), -2)),
                             "stack_bytes": int(round(d["stack_bytes"] * 1.15, -2)),
                             "instructions_per_cycle_mean": int(round(d["instructions_per_cycle_mean"] * (1 + margin), -1))}
                        for pn, d in doc["presets"].items()}
        if "dual_panda" in doc:
            t["dual_panda"] = {"instructions_per_cycle_mean":
                               int(round(doc["dual_panda"]["instructions_per_cycle_mean"] * (1 + margin), -1))}
        t["max_abs_error_vs_host"] = 0.0
        out[name] = _no_higher(t, old.get(name, {}))
    BUDGET.write_text(json.dumps(out, indent=2) + "\n")
    return out


def _no_higher(new, old):
    """A budget written from a run only ever comes down: each figure is the lower of the run's (with its margin)
    and the budget's before (a goal written into it, as planar3's 24,000 B of flash, stays). Raising one is a
    decision to make by hand, with its reason in _about."""
    if isinstance(new, dict):
        return {k: (_no_higher(v, old[k]) if isinstance(old, dict) and k in old else v) for k, v in new.items()}
    if isinstance(new, (int, float)) and isinstance(old, (int, float)) and not isinstance(old, bool):
        return min(new, old)
    return new


def stage_figure(results: dict, path: pathlib.Path) -> pathlib.Path:
    """The cost of each stage of the cycle (instructions per cycle, the VDC_PROFILE image's mean), per form
    (planar: the paper's board, whose preset planar3 runs this form; spatial) and target: a bar per target
    in each stage's row. Written by every `make timing` (build/timing/per_stage.png)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    forms = [f for f in ("planar", "spatial") if any(f in r.get("forms", {}) for r in results.values())]
    fig, axes = plt.subplots(1, len(forms), figsize=(6 * len(forms), 5), squeeze=False)
    for ax, form in zip(axes[0], forms):
        targets = [t for t, r in results.items() if form in r.get("forms", {})]
        stages = list(results[targets[0]]["forms"][form]["per_block_instructions_mean"])
        y = np.arange(len(stages))
        h = 0.8 / len(targets)
        for j, t in enumerate(targets):
            per = results[t]["forms"][form]["per_block_instructions_mean"]
            ax.barh(y + (j - (len(targets) - 1) / 2) * h, [per.get(st, 0.0) for st in stages], height=h,
                    label=f"{t}: {results[t]['forms'][form]['instructions_per_cycle_mean']:,.0f} per cycle")
        ax.set_yticks(y, stages)
        ax.invert_yaxis()
        ax.set_xlabel("instructions per cycle (mean)")
        ax.set_title(f"{form} form")
        ax.grid(axis="x", alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    fig.suptitle("The cycle's cost per stage (QEMU, the profiling images)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("firmware", "timing", "check", "budget"),
                    help="budget: run, then write timing_budget.json from the run (a 5 %% margin)")
    a = ap.parse_args(argv)
    if a.what == "firmware":
        firmware()
        print(f"images: {ROOT / 'build' / 'fw'}/cortex-m{{4,7}}/replay.elf, replay_prof.elf")
        return 0
    res = timing()
    print(f"per-stage cost: {stage_figure(res, OUT / 'per_stage.png')}")
    if a.what == "budget":
        write_budget(res)
    rc = check(res)
    return rc if a.what == "check" else (rc if rc else 0)


if __name__ == "__main__":
    sys.exit(main())
