#!/usr/bin/env bash
# Cross-compiles the controller library for Cortex-M4F (float build) with the
# strict flags of the firmware and fails if any object needs double-precision
# code: soft-float double helpers (__aeabi_d*, __aeabi_f2d, __aeabi_i2d, ...)
# or double libm functions (sin, cos, sqrt, exp, ...).
# Usage: check_firmware_float.sh            build and scan the library
#        check_firmware_float.sh --scan O...  only scan the given objects
set -euo pipefail
scan() {
  local undef bad
  undef=$(arm-none-eabi-nm -u "$@" | awk 'NF==2 {print $2}' | sort -u)
  bad=$(echo "$undef" | grep -E '^__aeabi_(d|f2d|i2d|ui2d|l2d|ul2d)|^(sin|cos|tan|sqrt|exp|log|pow|fabs|atan2|atan|asin|acos|floor|ceil|fmod)$' || true)
  if [ -n "$bad" ]; then
    echo "check_firmware_float: double-precision code in the float build:" >&2
    echo "$bad" >&2
    return 1
  fi
}
if [ "${1:-}" = "--scan" ]; then
  shift
  scan "$@"
  exit $?
fi
cd "$(dirname "$0")/.."
out=build/cortex-m4f
mkdir -p "$out"
CC=arm-none-eabi-gcc
FLAGS=(-std=c99 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2
       -Wall -Wextra -Werror -Wdouble-promotion -Wconversion -Wno-sign-conversion -Wshadow -pedantic
       -ffunction-sections -fdata-sections -fno-math-errno -Ifirmware/include)
for src in firmware/src/*.c; do
  "$CC" "${FLAGS[@]}" -c "$src" -o "$out/$(basename "${src%.c}").o"
done
arm-none-eabi-ar rcs "$out/libvdc_f.a" "$out"/*.o
scan "$out"/*.o
arm-none-eabi-size -t "$out/libvdc_f.a" | tail -1 | awk '{printf "cortex-m4f float build: text %d B, data %d B, bss %d B; no double-precision symbols\n", $1, $2, $3}'
