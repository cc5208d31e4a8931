#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang, -fsanitize=fuzzer,address,undefined)
# and runs each for SECONDS (default 60) on a copy of its seed corpus.
#   tools/fuzz.sh [SECONDS] [TARGET ...]     -> build/fuzz/report.json
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-60}; shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(fuzz_lcm_state fuzz_can_frames fuzz_can_fd_frames fuzz_params fuzz_ctrl_step fuzz_ctrl_step_fixed
                                    fuzz_can_frames_fixed)
out=build/fuzz
mkdir -p "$out"
CC=${CLANG:-clang}
POSIX=firmware/platform/posix
LCM_INC=$(.venv/bin/python -c "import lcm, pathlib; print(pathlib.Path(lcm.__file__).parents[1] / 'include')")
FLAGS=(-g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
       -Ifirmware/include -I$POSIX -Ibuild/lcm/c -Ibuild/can -I"$LCM_INC" -Itests/fuzz)
LIB=(firmware/src/*.c $POSIX/app.c $POSIX/app_posix.c $POSIX/app_msgs.c $POSIX/params_file.c $POSIX/can_rx.c $POSIX/can_fd.c $POSIX/can_crc.c
     build/can/dualarm_vdc.c build/can/dualarm_vdc_fd.c build/lcm/c/*.c)
echo "{" > "$out/report.json.tmp"
first=1
# fuzz_ctrl_step_fixed: fuzz_ctrl_step.c on the fixed-point build (docs/fixed-point.md), the law's sources and the
# target as C++20, each through a wrapper that keeps C linkage, with vdc_qreal.cpp; the planar3 preset.
# fuzz_can_frames_fixed: fuzz_can_frames.c on that build, with the controller core and the fixed-point CAN decode
# and encode (can_rx.c) as C++ too, as the M3 image and vdc_ctrl_app_q3 build them; the generated codec as C
cxx_wrap() {   # cxx_wrap SOURCE: the wrapper's path
  local w="$out/q/$(basename "$1" .c).cpp"
  printf '/* %s as C++ */\nextern "C" {\n#include "%s"\n}\n' "$1" "$PWD/$1" > "$w"
  echo "$w"
}
for t in "${targets[@]}"; do
  if [ "$t" = fuzz_ctrl_step_fixed ] || [ "$t" = fuzz_can_frames_fixed ]; then
    mkdir -p "$out/q"
    qsrc=()
    for f in firmware/src/*.c; do
      [ "$(basename "$f")" = vdc_fastmath.c ] || qsrc+=("$(cxx_wrap "$f")")
    done
    extra=()
    if [ "$t" = fuzz_can_frames_fixed ]; then
      for f in app.c app_posix.c params_file.c can_rx.c can_crc.c; do extra+=("$(cxx_wrap "$POSIX/$f")"); done
      "$CC" -g -O1 -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -Ibuild/can \
        -c build/can/dualarm_vdc.c -o "$out/q/dualarm_vdc_codec.o"
      extra+=("$out/q/dualarm_vdc_codec.o")
    fi
    "${CLANGXX:-clang++}" -std=c++20 -DVDC_REAL_Q -DVDC_PRESET_PLANAR3 -DVDC_QREAL_HOST=1 -g -O1 \
      -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -Ifirmware/include \
      -Ifirmware/src -I$POSIX -Ibuild/lcm/c -Ibuild/can -I"$LCM_INC" -Itests/fuzz \
      "$(cxx_wrap "tests/fuzz/${t%_fixed}.c")" "${qsrc[@]}" "${extra[@]}" firmware/src/vdc_qreal.cpp -o "$out/$t"
  else
    "$CC" "${FLAGS[@]}" "tests/fuzz/$t.c" "${LIB[@]}" -lm -o "$out/$t"
  fi
  corpus="$out/corpus/$t"
  mkdir -p "$corpus" "$out/artifacts/$t"
  cp -n tests/fuzz/corpus/${t%_fixed}/* "$corpus"/ 2>/dev/null || true   # a fixed-point target: its float twin's seeds
  set +e
  "$out/$t" -max_total_time="$secs" -print_final_stats=1 -artifact_prefix="$out/artifacts/$t/" "$corpus" \
    > "$out/$t.log" 2>&1
  rc=$?
  set -e
  runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$out/$t.log" | grep -oE '[0-9]+$' || echo 0)
  crashes=$(ls "$out/artifacts/$t" | wc -l)
  [ $first -eq 1 ] || echo "," >> "$out/report.json.tmp"
  first=0
  printf '  "%s": {"seconds": %s, "executions": %s, "crashes": %s, "exit_code": %s}' "$t" "$secs" "${runs:-0}" "$crashes" "$rc" >> "$out/report.json.tmp"
  echo "$t: ${runs:-0} executions in ${secs} s, $crashes crashes (exit $rc)"
  if [ $rc -ne 0 ] || [ "$crashes" -ne 0 ]; then
    tail -30 "$out/$t.log" >&2
    fail=1
  fi
done
echo "" >> "$out/report.json.tmp"; echo "}" >> "$out/report.json.tmp"
mv "$out/report.json.tmp" "$out/report.json"
exit ${fail:-0}
