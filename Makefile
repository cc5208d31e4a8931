# dualarm-vdc front door. `make test` and `make run` install what is missing.
SHELL := /bin/bash
BUILD := build
HOST := $(BUILD)/host
PY := .venv/bin/python
DV := .venv/bin/dualarm-vdc

.PHONY: flash flash-check lcm-java lcm-spy lcm-logplayer-gui export cmake-package franka-sim franka-reflex help wheel-check dual-panda-hil dual-panda-can sweep svd-header smoke hil-bench robustness analyze test-sanitizers fuzz fuzz-smoke firmware timing timing-check all deps lcm-types can-codec build test test-c test-py firmware-check clean run bench hil-lcm hil-can pil franka

all: build ## the same as build

help: ## this list
	@grep -hE '^[a-z][a-z0-9_-]*:.*## ' $(MAKEFILE_LIST) | sed -E 's/^([a-z0-9_-]+):.*## (.*)$$/\1\t\2/' | \
	  awk -F'\t' '{ printf "  %-16s %s\n", $$1, $$2 }'

deps: ## install what is missing: Debian packages, .venv, this package (editable)
	@tools/bootstrap.sh

LCM_INC = $(shell .venv/bin/python -c "import lcm, pathlib; print(pathlib.Path(lcm.__file__).parents[1] / 'include')" 2>/dev/null)

$(HOST)/build.ninja: firmware/CMakeLists.txt host/CMakeLists.txt $(BUILD)/lcm/.stamp $(BUILD)/can/.stamp | deps
	@cmake -S host -B $(HOST) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLCM_INCLUDE_DIR=$(LCM_INC) -DLCM_LIB_DIR=$(LCM_INC)/../lib >/dev/null

build: deps lcm-types can-codec svd-header $(HOST)/build.ninja ## the host build: controller libraries, plant, controller process, plant host (build/host)
	@cmake --build $(HOST)

# LCM types: lcm-gen (from the pinned PyPI wheel) writes C (no pub/sub, so only
# lcm_coretypes.h is needed), C++ and Python into build/lcm; nothing is committed.
LCM_TYPES := $(wildcard lcm_types/*.lcm)
LCM_OUT := $(BUILD)/lcm
$(LCM_OUT)/.stamp: $(LCM_TYPES) | deps
	@rm -rf $(LCM_OUT) && mkdir -p $(LCM_OUT)/c $(LCM_OUT)/cpp $(LCM_OUT)/python
	@.venv/bin/lcm-gen --c --c-no-pubsub --c-cpath $(LCM_OUT)/c --c-hpath $(LCM_OUT)/c \
	  --cpp --cpp-hpath $(LCM_OUT)/cpp --python --ppath $(LCM_OUT)/python $(LCM_TYPES)
	@touch $@

lcm-types: $(LCM_OUT)/.stamp ## lcm-gen's C, C++ and Python types into build/lcm

# Java LCM types for lcm-spy and lcm-logplayer-gui (needs a JDK: javac, jar); lcm.jar comes with the lcm wheel
LCM_JAR = $(shell .venv/bin/python -c "import lcm, pathlib; print(pathlib.Path(lcm.__file__).parents[1] / 'share' / 'java' / 'lcm.jar')" 2>/dev/null)
LCM_JAVA_JAR := $(LCM_OUT)/java/dualarm_lcm_types.jar
$(LCM_JAVA_JAR): $(LCM_OUT)/.stamp
	@command -v javac >/dev/null && command -v jar >/dev/null || \
	  { echo "lcm-java: needs a JDK (javac, jar), e.g. apt-get install default-jdk-headless" >&2; exit 1; }
	@rm -rf $(LCM_OUT)/java && mkdir -p $(LCM_OUT)/java/src $(LCM_OUT)/java/classes
	@.venv/bin/lcm-gen --java --jpath $(LCM_OUT)/java/src $(LCM_TYPES)
	@javac -nowarn -encoding UTF-8 -cp $(LCM_JAR) -d $(LCM_OUT)/java/classes $$(find $(LCM_OUT)/java/src -name '*.java')
	@jar cf $@ -C $(LCM_OUT)/java/classes .
lcm-java: $(LCM_JAVA_JAR) ## Java LCM types for lcm-spy and lcm-logplayer-gui (needs a JDK): build/lcm/java
lcm-spy: $(LCM_JAVA_JAR) ## lcm-spy with our types on its class path (ARGS passed on, e.g. --lcm-url=...)
	@CLASSPATH=$(LCM_JAVA_JAR) .venv/bin/lcm-spy $(ARGS)
lcm-logplayer-gui: $(LCM_JAVA_JAR) ## lcm-logplayer-gui with our types: make lcm-logplayer-gui ARGS=runs/paper/algorithm_1.lcmlog
	@CLASSPATH=$(LCM_JAVA_JAR) .venv/bin/lcm-logplayer-gui $(ARGS)

# The CAN codec: cantools generates C (single-precision scaling, as on the
# target) from the DBC into build/can; nothing is committed.
DBC := firmware/can/dualarm_vdc.dbc
DBC_FD := firmware/can/dualarm_vdc_fd.dbc
$(BUILD)/can/.stamp: $(DBC) $(DBC_FD) | deps
	@rm -rf $(BUILD)/can && mkdir -p $(BUILD)/can
	@.venv/bin/python -m cantools generate_c_source --use-float $(DBC) -o $(BUILD)/can >/dev/null
	@.venv/bin/python -m cantools generate_c_source --use-float $(DBC_FD) -o $(BUILD)/can >/dev/null
	@touch $@

can-codec: $(BUILD)/can/.stamp $(BUILD)/can/dbc_rx_ids.h ## cantools' C codec of the DBCs into build/can

# The bxCAN acceptance filters of the STM32F405 port: the identifiers the controller receives, per bus.
$(BUILD)/can/dbc_rx_ids.h: $(DBC) tools/dbc_rx_ids.py $(BUILD)/can/.stamp
	@.venv/bin/python tools/dbc_rx_ids.py $(DBC) $@

# The STM32F405's register definitions, generated from the part's SVD file as shipped in
# the cmsis-svd 0.4 source distribution on PyPI (both checked by SHA-256); nothing is committed.
SVD_DIR := $(BUILD)/svd
SVD_TGZ_SHA256 := b5f439fc6bbc43c9b56dd822f1f764359d503c685a42f913a1cfc2a3c6c42b2c
SVD_SHA256 := d431218e763d029c46b4d1e54e68b33f6ac7ff01a45d3e40e58858a0cb137e00
SVD_PERIPHERALS := RCC,FLASH,GPIOA,GPIOB,USART1,USART2,USART3,TIM2,TIM5,CAN1,CAN2,DBG
$(SVD_DIR)/STM32F40x.svd: | deps
	@mkdir -p $(SVD_DIR)/dl
	@test -f $(SVD_DIR)/dl/cmsis-svd-0.4.tar.gz || .venv/bin/python -m pip download -q --no-deps --no-binary :all: \
	  cmsis-svd==0.4 -d $(SVD_DIR)/dl
	@echo "$(SVD_TGZ_SHA256)  $(SVD_DIR)/dl/cmsis-svd-0.4.tar.gz" | sha256sum -c --quiet
	@tar -xzf $(SVD_DIR)/dl/cmsis-svd-0.4.tar.gz -O cmsis-svd-0.4/cmsis_svd/data/STMicro/STM32F40x.svd > $@.tmp
	@mv $@.tmp $@
$(SVD_DIR)/stm32f40x.h: $(SVD_DIR)/STM32F40x.svd tools/svd_header.py Makefile
	@.venv/bin/python tools/svd_header.py $< $@ --peripherals $(SVD_PERIPHERALS) --sha256 $(SVD_SHA256) \
	  --source "(cmsis-svd 0.4 sdist, PyPI)"
svd-header: $(SVD_DIR)/stm32f40x.h ## the STM32F405's register header from its SVD file (build/svd)

test-c: build ## the cmocka tests (ctest)
	@cd $(HOST) && ctest --output-on-failure

# franka-sim (the FCI's communication constraints, docs/franka.md) pins numpy 1.26 and MuJoCo < 3.3: a venv of its own
FRANKA_SIM_VERSION := 1.1.7
$(BUILD)/franka-sim/.installed-$(FRANKA_SIM_VERSION):
	@rm -rf $(BUILD)/franka-sim && python3 -m venv $(BUILD)/franka-sim
	@$(BUILD)/franka-sim/bin/pip install -q franka-sim==$(FRANKA_SIM_VERSION)
	@touch $@
franka-sim: $(BUILD)/franka-sim/.installed-$(FRANKA_SIM_VERSION) ## franka-sim in its own venv (build/franka-sim)

# the reflex case: a stalled controller process against franka-sim's communication constraints
franka-reflex: build franka-sim ## a controller process stalled against franka-sim: the reflex (runs/franka-reflex)
	@$(DV) franka-reflex $(ARGS)

test-py: build franka-sim ## the Python tests (pytest)
	@$(PY) -m pytest -q tests/python

# a run as MCAP for Foxglove and PlotJuggler: make export ARGS="runs/paper" (every .lcmlog and .npz there)
export: build ## a run's LCM logs and records as MCAP with JSON schemas (ARGS: files or directories)
	@$(DV) export $(ARGS)

# the firmware library as a CMake package: installed, consumed by find_package and add_subdirectory, pkg-config,
# cross-built for the M4F and M7 with the toolchain file (tests/cmake_consumer/check.sh; build/cmake-package)
cmake-package: deps ## the library installed and consumed as a CMake package, both ways, and cross-built
	@tests/cmake_consumer/check.sh

firmware-check: deps ## the firmware's sources use no double-precision code
	@tools/check_firmware_float.sh

# timing-check before test-py: test_timing.py reads the JSON timing-check writes (and remakes a stale one)
test: build firmware-check cmake-package flash-check test-c timing-check test-py test-sanitizers fuzz-smoke analyze ## every test: C, CMake package, Python, timing check, sanitizers, fuzz smoke, static analysis

# The paper's scenario, four algorithms, in-process lockstep: logs, metrics, figures in runs/paper/.
# Extra arguments: make run ARGS="--set environment.stiffness=20000"
run: build ## the paper's scenario, four algorithms, in-process (runs/paper); ARGS passed on
	@$(DV) run $(ARGS)

# Sweeps of batch runs on Dask (docs/sweeps.md): ARGS="--spec host/sweeps/<name>.toml ..."
sweep: build ## a sweep of batch runs on Dask; ARGS="--spec host/sweeps/NAME.toml ..."
	@$(DV) sweep $(ARGS)

# Host-in-the-loop: controller (vdc_ctrl_app) and plant host (dp_hil, C++) as separate
# processes, algorithm 1 of the paper's scenario, lockstep (ARGS="--realtime" for the
# 1 kHz wall clock with absolute deadlines).
# LCM multicast stays inside a private network namespace (unshare --net).
hil-lcm: build ## host-in-the-loop over LCM, controller and plant host as processes (runs/hil-lcm)
	@$(DV) hil --transport lcm --progress $(ARGS)

hil-can: build ## host-in-the-loop over CAN-slcan (runs/hil-can)
	@$(DV) hil --transport can --progress $(ARGS)

# The dual-Panda scenario against the controller process: over LCM (in a private network namespace),
# and over CAN FD on a python-can bus; ARGS passed on (--cycles N, --fault KIND@CYCLE, --out DIR).
dual-panda-hil: build ## the dual-Panda scenario over LCM against the controller process (runs/dual_panda_hil)
	@$(DV) dual-panda-hil $(ARGS)

dual-panda-can: build ## the dual-Panda scenario over CAN FD against the controller process (runs/dual_panda_canfd_process)
	@$(DV) dual-panda-can --process $(ARGS)

# Cortex-M4F (mps2-an386) and Cortex-M7 (mps2-an500) images; QEMU runs them:
# agreement with the host's float build and the instructions of one cycle.
firmware: build ## the Cortex-M images (build/fw)
	@$(DV) timing firmware

timing: build ## the images in QEMU: agreement with the host, instructions per cycle (build/timing)
	@$(DV) timing timing

timing-check: build ## timing, failing on disagreement or a budget exceeded
	@$(DV) timing check

# AddressSanitizer + UndefinedBehaviorSanitizer: every C and C++ part (controller,
# plant, loop, controller process, codec) rebuilt into build/asan; the cmocka tests,
# and the Python tests that drive those libraries and processes, run against it.
SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
SAN_TESTS := tests/python/test_plant.py tests/python/test_spatial_plant.py tests/python/test_cycle.py tests/python/test_loops.py \
  tests/python/test_vdc_pinocchio.py tests/python/test_kinematics.py tests/python/test_force_separation.py \
  tests/python/test_fastmath.py tests/python/test_fixed_point.py tests/python/test_hil_lcm.py::test_lcm_faults \
  tests/python/test_hil_lcm.py::test_controller_refuses_a_bad_parameter_file \
  tests/python/test_hil_can.py::test_can_faults tests/python/test_hil_can.py::test_round_trips_python_c_and_across \
  tests/python/test_hil_host.py::test_every_fault_kind_runs tests/python/test_hil_host.py::test_transport_json_is_counted_from_the_run \
  tests/python/test_hil_host.py::test_realtime_over_can
test-sanitizers: build ## ASan+UBSan builds of every C and C++ part, and the tests against them
	@cmake -S host -B $(BUILD)/asan -G Ninja -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_C_FLAGS=$(SAN)" \
	  "-DCMAKE_CXX_FLAGS=$(SAN)" "-DCMAKE_EXE_LINKER_FLAGS=$(SAN)" "-DCMAKE_SHARED_LINKER_FLAGS=$(SAN)" \
	  -DLCM_INCLUDE_DIR=$(LCM_INC) -DLCM_LIB_DIR=$(LCM_INC)/../lib >/dev/null
	@cmake --build $(BUILD)/asan
	@cd $(BUILD)/asan && ctest --output-on-failure
	@LD_PRELOAD="$$(gcc -print-file-name=libasan.so) $$(gcc -print-file-name=libubsan.so)" \
	  ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 VDC_BUILD_DIR=$(BUILD)/asan \
	  $(PY) -m pytest -q $(SAN_TESTS)

# cppcheck (+ MISRA C:2012 addon) and clang-tidy on firmware/; findings against
# firmware/analysis_baseline.json, each with its rationale in docs/static-analysis.md
analyze: deps ## cppcheck (MISRA addon) and clang-tidy against the baseline
	@$(PY) tools/analyze.py

# libFuzzer (clang): FUZZ_SECONDS per target (make fuzz: 60; make test: a 10 s smoke run)
FUZZ_SECONDS ?= 60
fuzz: build ## libFuzzer, FUZZ_SECONDS (60) per target
	@tools/fuzz.sh $(FUZZ_SECONDS)

fuzz-smoke: build ## libFuzzer, 10 s per target
	@tools/fuzz.sh 10

# Fault injection, SIGKILL of the host, fuzzing (FUZZ_SECONDS per target), sanitizers,
# analysers and a real-time soak (SOAK_SECONDS, 1 % message loss) -> runs/robustness/report.json
# (SOAK_SECONDS: 600 here, 60 for make hil-bench; ROBUSTNESS_SKIP: steps to leave out; ROBUSTNESS_CELLS: the
# safety matrix's cells, all by default)
robustness: build ## faults, stalls, fuzzing, sanitizers, analysers, soak, board (runs/robustness/report.json)
	@$(DV) robustness --fuzz-seconds $(FUZZ_SECONDS) --soak-seconds $(or $(SOAK_SECONDS),600) \
	  --skip "$(ROBUSTNESS_SKIP)" --matrix-cells "$(ROBUSTNESS_CELLS)" \
	  --soak-repeats $(or $(SOAK_REPEATS),1)

# The plant host measured (runs/hil-bench/bench.json): lockstep cycles/s over LCM and
# CAN-slcan, the LCM ping-pong floor, and
# real-time runs of SOAK_SECONDS (60) per transport beside the machine's own floor.
HIL_BENCH_ARGS ?=
hil-bench: build ## the plant host measured (runs/hil-bench/bench.json)
	@$(DV) hil-bench --seconds $(or $(SOAK_SECONDS),60) $(HIL_BENCH_ARGS)

# Processor-in-the-loop: the Cortex-M4F, M7 and STM32F405 images and the M3 fixed-point image close the loop in QEMU against the
# CAN plant host, over two UARTs (runs/pil/<target>/timing.json); PIL_CYCLES (10000) per target.
pil: build ## processor-in-the-loop on M4F, M7, STM32F405 and (fixed point) M3 in QEMU (runs/pil)
	@$(DV) pil --target cortex-m4 --cycles $(or $(PIL_CYCLES),10000)
	@$(DV) pil --target cortex-m7 --cycles $(or $(PIL_CYCLES),10000)
	@$(DV) pil --target stm32f405 --cycles $(or $(PIL_CYCLES),10000)
	@$(DV) pil --target cortex-m3 --cycles $(or $(PIL_CYCLES),10000)
	@$(MAKE) -s -C firmware/targets/stm32f405 OUT=$(CURDIR)/$(BUILD)/fw/stm32f405 board && \
	  cat $(BUILD)/fw/stm32f405/board.memory

# Flash the STM32F405 board image through an ST-LINK: OpenOCD with the config checked in (FLASH_TOOL=pyocd or
# st-flash instead); KEY=FILE provisions the device key into the image first (dualarm-vdc board provision)
FLASH_TOOL ?= openocd
STM32_OUT := $(BUILD)/fw/stm32f405
flash: build ## flash the STM32F405 board (KEY=device key file; FLASH_TOOL=openocd|pyocd|st-flash)
	@$(MAKE) -s -C firmware/targets/stm32f405 OUT=$(CURDIR)/$(STM32_OUT) board
	@img=$(STM32_OUT)/board.elf; \
	if [ -n "$(KEY)" ]; then $(DV) board provision $$img $(KEY) -o $(STM32_OUT)/board_provisioned.elf || exit 1; \
	  img=$(STM32_OUT)/board_provisioned.elf; \
	else echo "flash: no KEY given: the board will have no device key and take no parameter set" >&2; fi; \
	case "$(FLASH_TOOL)" in \
	  openocd) openocd -f firmware/targets/stm32f405/openocd.cfg -c "program $$img verify reset exit" ;; \
	  pyocd) $(PY) -m pyocd flash -t stm32f405rgtx $$img ;; \
	  st-flash) arm-none-eabi-objcopy -O binary $$img $${img%.elf}.bin && st-flash --reset write $${img%.elf}.bin 0x08000000 ;; \
	  *) echo "flash: FLASH_TOOL is openocd, pyocd or st-flash" >&2; exit 2 ;; \
	esac
flash-check: deps ## OpenOCD reads the board's flash config (firmware/targets/stm32f405/openocd.cfg); no probe needed
	@openocd -f firmware/targets/stm32f405/openocd.cfg -c shutdown >$(BUILD)/openocd-check.log 2>&1 || \
	  { cat $(BUILD)/openocd-check.log; echo "flash-check: openocd refused the config"; exit 1; }
	@echo "flash-check: openocd reads firmware/targets/stm32f405/openocd.cfg"

# Every command the README documents, in a short form, on this checkout (.ci/run runs it
# after make test, so a command that is broken on a fresh clone cannot land).
# Two FR3s through libfranka against the robot cell (franky-sim), algorithms 1-4: runs/dual_fr3 (docs/franka.md).
# Extra arguments: make franka ARGS="--algorithms 1 --seconds 3"; real arms: ARGS="--hosts A B --table-host T"
franka: build ## two FR3s through libfranka against the robot cell: runs/dual_fr3 (metrics.json, link.json)
	@$(DV) franka $(ARGS)

smoke: build ## every README command in a short form
	@tools/smoke.sh

# The wheel as a cluster's worker has it: built, installed alone into a new venv outside the checkout,
# a dask scheduler and worker from that venv, the smoke sweep run on them (runs/wheel-check.json)
wheel-check: build ## the wheel on a separate Dask scheduler and worker: the smoke sweep
	@$(PY) tools/wheel_check.py

# Timings (runs/bench/bench.json): the benchmark compiles against Pinocchio's
# headers and MuJoCo's library from the pinned wheels (about a minute, once).
SITE = $(shell .venv/bin/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])" 2>/dev/null)
bench: build ## timings on this machine (runs/bench/bench.json)
	@cmake -S host -B $(BUILD)/bench -G Ninja -DCMAKE_BUILD_TYPE=Release -DVDC_BUILD_TESTS=OFF \
	  -DLCM_INCLUDE_DIR=$(LCM_INC) -DLCM_LIB_DIR=$(LCM_INC)/../lib -DDP_BENCH=ON -DPIN_INCLUDE_DIR=$(SITE)/cmeel.prefix/include \
	  -DMUJOCO_DIR=$(SITE)/mujoco >/dev/null
	@cmake --build $(BUILD)/bench --target dp_bench
	@$(DV) bench

clean: ## remove build/
	rm -rf $(BUILD)
