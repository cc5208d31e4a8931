#!/usr/bin/env bash
# make smoke: every command the README documents, in a short form (fewer cycles,
# seconds of fuzzing and soak), each checked for the output it promises.
# .ci/run calls this after `make test` on a fresh clone.
set -euo pipefail
cd "$(dirname "$0")/.."
S=runs/smoke
rm -rf "$S" && mkdir -p "$S"
step() {   # step NAME OUTPUT-FILE COMMAND...
    local name=$1 want=$2
    shift 2
    local t0=$SECONDS
    rm -f "$want"      # it must be this run that writes it
    echo "smoke: $name: $*"
    if ! "$@" >"$S/$name.log" 2>&1; then
        tail -40 "$S/$name.log"
        echo "smoke: FAILED: $name ($*)"
        exit 1
    fi
    if [ ! -s "$want" ]; then
        tail -20 "$S/$name.log"
        echo "smoke: FAILED: $name wrote no $want"
        exit 1
    fi
    echo "smoke: $name ok ($((SECONDS - t0)) s)"
}
step run "$S/paper/metrics.json" make run ARGS="--set run.duration=1.0 --set run.algorithms=[1] --out $S/paper --progress never"
step run-fixed "$S/paper_fixed/metrics.json" make run ARGS="--set run.controller_scalar=fixed --set run.duration=1.0 \
    --set run.algorithms=[1] --out $S/paper_fixed --progress never"
step export "$S/paper/algorithm_1.mcap" make export ARGS="$S/paper"
step lcm-java build/lcm/java/dualarm_lcm_types.jar make lcm-java
step flash-check build/openocd-check.log make flash-check
step run-dual-panda "$S/dual_panda/metrics.json" make run ARGS="--scenario host/scenarios/dual_panda.toml \
    --set run.duration=1.0 --set run.algorithms=[1] --no-robustness --out $S/dual_panda --progress never"
step franka "$S/dual_fr3/link.json" make franka ARGS="--algorithms 1 --seconds 1 --out $S/dual_fr3"
step replay "$S/dual_fr3/replay_algorithm_1.gif" .venv/bin/dualarm-vdc replay "$S/dual_fr3" --fps 5 --size 160x120
step live "$S/dual_fr3/live.mcap" .venv/bin/dualarm-vdc live "$S/dual_fr3" --mcap "$S/dual_fr3/live.mcap" --fps 5
step ranges "$S/ranges.json" .venv/bin/dualarm-vdc ranges --samples 2 --algorithms 1 --out "$S/ranges.json"
step franka-reflex "$S/franka-reflex.json" make franka-reflex ARGS="--calm 300 --after 300 --report $S/franka-reflex.json"
step help "$S/help.txt" sh -c "make -s help > $S/help.txt && grep -q '^  run ' $S/help.txt"
step cli-help "$S/cli-help.txt" sh -c ".venv/bin/dualarm-vdc --help > $S/cli-help.txt && \
    .venv/bin/dualarm-vdc run --help | grep -q -- --no-robustness"
step dual-panda-hil "$S/spatial_hil/transport.json" make dual-panda-hil ARGS="--cycles 300 --fault nan@100 \
    --fault lose@150 --out $S/spatial_hil"
step dual-panda-can-inprocess "$S/spatial_can/transport.json" .venv/bin/dualarm-vdc dual-panda-can \
    --cycles 300 --out $S/spatial_can
step dual-panda-can "$S/spatial_can_process/transport.json" make dual-panda-can ARGS="--cycles 300 \
    --fault corrupt@100 --out $S/spatial_can_process"
step hil-lcm runs/hil-lcm/transport.json make hil-lcm ARGS="--cycles 500 --no-figures"
step hil-can runs/hil-can/transport.json make hil-can ARGS="--cycles 500 --no-figures"
step hil-lcm-persist runs/hil-lcm/transport.json make hil-lcm ARGS="--cycles 1500 --ctrl-persist $S/state.bin --fault restart@1200:100 --no-figures"
step hil-lcm-realtime runs/hil-lcm/transport.json make hil-lcm ARGS="--cycles 500 --realtime --no-figures"
step hil-can-realtime runs/hil-can/transport.json make hil-can ARGS="--cycles 500 --realtime --no-figures"
step firmware build/fw/cortex-m4/replay.elf make firmware
step timing build/timing/cortex-m4.json make timing
step pil runs/pil/cortex-m3/timing.json make pil PIL_CYCLES=300
step bench runs/bench/bench.json make bench
# robustness: every case must pass except the 3 s real-time soak, whose verdict depends on this machine's
# timing in those 3 s (a burst of late answers can still make the loop diverge); it must run
# and be reported
step robustness runs/robustness/report.json sh -c 'make robustness FUZZ_SECONDS=2 SOAK_SECONDS=3 \
    ROBUSTNESS_SKIP=sanitizers,analysers,stall_cases,real_stall_cases,board ROBUSTNESS_CELLS=lcm-lockstep; .venv/bin/python tools/smoke_robustness_check.py runs/robustness/report.json'
step hil-bench runs/hil-bench/bench.json sh -c 'make hil-bench SOAK_SECONDS=2 \
    HIL_BENCH_ARGS="--cycles 1000 --repeats 1 --floor-seconds 1" && \
    test -s runs/hil-bench/lcm-realtime/latency.png && test -s runs/hil-bench/can-realtime/latency.png'
step sweep runs/sweeps/smoke.parquet sh -c 'rm -rf runs/sweeps/smoke runs/sweeps/smoke.parquet && make sweep ARGS="--spec host/sweeps/smoke.toml --no-progress"'
step canlog "$S/hil-can.asc" .venv/bin/python tools/canlog.py convert runs/hil-can/algorithm_1.lcmlog "$S/hil-can.asc"
step wheel-check runs/wheel-check.json make wheel-check
echo "smoke: every README command ran"
