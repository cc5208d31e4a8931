#!/usr/bin/env bash
# The firmware library as a CMake package, tried as a user's project would (make cmake-package):
#   1. firmware/ configured on its own, built and installed into a prefix: the static and shared libraries,
#      the headers, dualarm_vdcConfig.cmake (+ version file, exported targets) and the pkg-config files;
#   2. the consumer project against the installed package (find_package) and by add_subdirectory of the
#      checkout's firmware/ (whose tests are then off by default): each builds and runs one cycle per scalar;
#   3. a program built against the pkg-config file runs the same cycle;
#   4. the library cross-built for the Cortex-M4F and the M7 with the toolchain file: ARM objects with the
#      FPU's attributes.
# Every step's failure fails the script. OUT (default build/cmake-package) holds the builds and the prefix.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${OUT:-build/cmake-package}
rm -rf "$OUT"
PREFIX=$PWD/$OUT/prefix
G=(-G Ninja)

echo "cmake-package: firmware/ alone, installed into $OUT/prefix"
cmake -S firmware -B "$OUT/lib" "${G[@]}" -DCMAKE_BUILD_TYPE=Release -DVDC_BUILD_TESTS=OFF \
      -DCMAKE_INSTALL_PREFIX="$PREFIX" >/dev/null
cmake --build "$OUT/lib" >/dev/null
cmake --install "$OUT/lib" >/dev/null
for f in include/vdc/vdc.h include/vdc/vdc_version.h lib/libvdc_f.a lib/libvdc_d.a lib/libvdc_f.so \
         lib/cmake/dualarm_vdc/dualarm_vdcConfig.cmake lib/cmake/dualarm_vdc/dualarm_vdcConfigVersion.cmake \
         lib/cmake/dualarm_vdc/dualarm_vdcTargets.cmake lib/pkgconfig/dualarm_vdc_f.pc lib/pkgconfig/dualarm_vdc_d.pc; do
  # GNUInstallDirs may choose lib64 or lib/<multiarch>: look for the file under the prefix
  name=${f#lib/}
  if [ "$name" = "$f" ]; then test -f "$PREFIX/$f"; else
    found=$(find "$PREFIX" -path "*/$name" | head -1); test -n "$found" || { echo "missing: $f"; exit 1; }
  fi
done
LIBDIR=$(dirname "$(find "$PREFIX" -name libvdc_f.a | head -1)")
# the package's version is the header's
want=$(sed -n 's/^#define VDC_VERSION_STRING "\(.*\)"$/\1/p' firmware/include/vdc/vdc_version.h)
grep -q "set(PACKAGE_VERSION \"$want\")" "$LIBDIR/cmake/dualarm_vdc/dualarm_vdcConfigVersion.cmake" || \
  { echo "the CMake package's version is not the header's $want"; exit 1; }
[ "$(PKG_CONFIG_PATH="$LIBDIR/pkgconfig" pkg-config --modversion dualarm_vdc_f)" = "$want" ] || \
  { echo "the pkg-config version is not the header's $want"; exit 1; }

for mode in package subdirectory; do
  echo "cmake-package: the consumer project by $mode"
  cmake -S tests/cmake_consumer -B "$OUT/consumer-$mode" "${G[@]}" -DCMAKE_BUILD_TYPE=Release \
        -DVDC_CONSUME=$mode -DCMAKE_PREFIX_PATH="$PREFIX" >/dev/null
  cmake --build "$OUT/consumer-$mode" >/dev/null
  if [ "$mode" = subdirectory ]; then
    # add_subdirectory gives the library alone: no test of the firmware's was configured
    ! grep -q "test_ctrl" "$OUT/consumer-$mode/build.ninja"
  fi
  for v in f d; do "$OUT/consumer-$mode/one_cycle_$v"; done
done

echo "cmake-package: a program built with pkg-config"
for v in f d; do
  flags=$(PKG_CONFIG_PATH="$LIBDIR/pkgconfig" pkg-config --cflags --libs --static "dualarm_vdc_$v")
  # shellcheck disable=SC2086
  cc -std=c99 -o "$OUT/pc_one_cycle_$v" tests/cmake_consumer/one_cycle.c $flags
  LD_LIBRARY_PATH="$LIBDIR" "$OUT/pc_one_cycle_$v"   # the prefix is not in the loader's path
done

for cpu in cortex-m4 cortex-m7; do
  echo "cmake-package: the library for $cpu with firmware/cmake/arm-none-eabi.cmake"
  cmake -S firmware -B "$OUT/$cpu" "${G[@]}" -DCMAKE_BUILD_TYPE=MinSizeRel \
        -DCMAKE_TOOLCHAIN_FILE="$PWD/firmware/cmake/arm-none-eabi.cmake" -DVDC_CPU=$cpu >/dev/null
  cmake --build "$OUT/$cpu" >/dev/null
  test ! -e "$OUT/$cpu/libvdc_f.so"                  # static only on a microcontroller
  # every object of the library: ARMv7E-M, the CPU's FPU (M4F: VFPv4-D16 single precision; M7: FPv5-D16),
  # floating-point arguments in FPU registers (hard float)
  case $cpu in cortex-m4) fpu="VFPv4-D16" ;; cortex-m7) fpu="FPv5/FP-D16 for ARMv8" ;; esac
  attrs=$(arm-none-eabi-readelf -A "$OUT/$cpu/libvdc_f.a")
  n=$(grep -c "^File: " <<<"$attrs")
  for tag in "Tag_CPU_arch: v7E-M" "Tag_FP_arch: $fpu" "Tag_ABI_VFP_args: VFP registers"; do
    [ "$(grep -cF "$tag" <<<"$attrs")" -eq "$n" ] || { echo "$cpu: not every one of $n objects has $tag"; exit 1; }
  done
done
echo "cmake-package: ok (installed, found, added as a subdirectory, pkg-config, Cortex-M4F and M7)"
