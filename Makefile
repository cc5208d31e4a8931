# dualarm-vdc front door. `make test` and `make run` install what is missing.
SHELL := /bin/bash
BUILD := build
HOST := $(BUILD)/host
PY := .venv/bin/python

.PHONY: firmware timing timing-check all deps lcm-types can-codec build test test-c test-py firmware-check clean run bench hil-lcm hil-can

all: build

deps:
	@tools/bootstrap.sh

LCM_INC = $(shell .venv/bin/python -c "import lcm, pathlib; print(pathlib.Path(lcm.__file__).parents[1] / 'include')" 2>/dev/null)

$(HOST)/build.ninja: firmware/CMakeLists.txt host/CMakeLists.txt $(BUILD)/lcm/.stamp $(BUILD)/can/.stamp | deps
	@cmake -S host -B $(HOST) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLCM_INCLUDE_DIR=$(LCM_INC) -DLCM_LIB_DIR=$(LCM_INC)/../lib >/dev/null

build: deps lcm-types can-codec $(HOST)/build.ninja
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

lcm-types: $(LCM_OUT)/.stamp

# The CAN codec: cantools generates C (single-precision scaling, as on the
# target) from the DBC into build/can; nothing is committed.
DBC := firmware/can/dualarm_vdc.dbc
$(BUILD)/can/.stamp: $(DBC) | deps
	@rm -rf $(BUILD)/can && mkdir -p $(BUILD)/can
	@.venv/bin/python -m cantools generate_c_source --use-float $(DBC) -o $(BUILD)/can >/dev/null
	@touch $@

can-codec: $(BUILD)/can/.stamp

test-c: build
	@cd $(HOST) && ctest --output-on-failure

test-py: build
	@$(PY) -m pytest -q tests/python

firmware-check: deps
	@tools/check_firmware_float.sh

test: build firmware-check test-c test-py timing-check

# The paper's scenario, four algorithms, in-process lockstep: logs, metrics, figures in runs/paper/.
# Extra arguments: make run ARGS="--set environment.stiffness=20000"
run: build
	@PYTHONPATH=host $(PY) -m dualarm_vdc.run $(ARGS)

# Host-in-the-loop: controller and plant as separate processes, algorithm 1 of
# the paper's scenario, lockstep (ARGS="--realtime" for the 1 kHz wall clock).
# LCM multicast stays inside a private network namespace (unshare --net).
hil-lcm: build
	@PYTHONPATH=host $(PY) -m dualarm_vdc.hil --transport lcm --progress $(ARGS)

hil-can: build
	@PYTHONPATH=host $(PY) -m dualarm_vdc.hil --transport can --progress $(ARGS)

# Cortex-M4F (mps2-an386) and Cortex-M7 (mps2-an500) images; QEMU runs them:
# agreement with the host's float build and the instructions of one cycle.
firmware: build
	@PYTHONPATH=host $(PY) -m dualarm_vdc.timing firmware

timing: build
	@PYTHONPATH=host $(PY) -m dualarm_vdc.timing timing

timing-check: build
	@PYTHONPATH=host $(PY) -m dualarm_vdc.timing check

# Timings (runs/bench/bench.json): the benchmark compiles against Pinocchio's
# headers and MuJoCo's library from the pinned wheels (about a minute, once).
SITE = $(shell .venv/bin/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])" 2>/dev/null)
bench: build
	@cmake -S host -B $(BUILD)/bench -G Ninja -DCMAKE_BUILD_TYPE=Release -DVDC_BUILD_TESTS=OFF \
	  -DLCM_INCLUDE_DIR=$(LCM_INC) -DDP_BENCH=ON -DPIN_INCLUDE_DIR=$(SITE)/cmeel.prefix/include \
	  -DMUJOCO_DIR=$(SITE)/mujoco >/dev/null
	@cmake --build $(BUILD)/bench --target dp_bench
	@PYTHONPATH=host $(PY) -m dualarm_vdc.bench

clean:
	rm -rf $(BUILD)
