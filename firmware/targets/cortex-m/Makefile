# Cortex-M images of the controller (make firmware / make timing call this).
#   make -C firmware/targets/cortex-m BOARD=mps2-an386 OUT=../../../build/fw/cortex-m4 DATA=.../replay_data.c
# BOARD mps2-an386: Cortex-M4F, -mfpu=fpv4-sp-d16; mps2-an500: Cortex-M7, -mfpu=fpv5-d16; mps2-an385:
# Cortex-M3, no FPU (the float code in software: libgcc's __aeabi_f*).
# Two images each: replay.elf (outputs and whole-cycle ticks) and replay_prof.elf
# (VDC_PROFILE: ticks per block). CONTRACT=off (default) builds with
# -ffp-contract=off, as the host build, for the agreement check.
BOARD ?= mps2-an386
OUT ?= ../../../build/fw/$(BOARD)
DATA ?= $(OUT)/replay_data.c
CONTRACT ?= off
# PRESET: empty for the default build (two spatial arms of up to 7 joints, vdc_config.h), planar3 for
# the paper's board (3 joints per arm, the planar VDC form only)
PRESET ?=
ROOT := ../../..
COMMON := ../common
include $(COMMON)/opt.mk
CC := arm-none-eabi-gcc
SIZE := arm-none-eabi-size

ifeq ($(BOARD),mps2-an386)
  CPU := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
else ifeq ($(BOARD),mps2-an500)
  CPU := -mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard
else ifeq ($(BOARD),mps2-an385)
  CPU := -mcpu=cortex-m3 -mthumb -mfloat-abi=soft
else
  $(error unknown BOARD $(BOARD): mps2-an386, mps2-an500 or mps2-an385)
endif

CFLAGS := $(CPU) $(OPT) -std=c99 -ffp-contract=$(CONTRACT) -fno-math-errno -ffunction-sections -fdata-sections \
          -Wall -Wextra -Werror -Wdouble-promotion -I$(ROOT)/firmware/include -I$(ROOT)/firmware/src -I. -I$(COMMON) -I$(dir $(DATA))
# PARAM_NAMES=1 keeps the parameter table's names in the image (1.3 kB of flash); by default a refusal names
# its entry by index, which the host resolves (vdc_params.h: VDC_NO_PARAM_NAMES)
PARAM_NAMES ?= 0
ifneq ($(PARAM_NAMES),1)
  CFLAGS += -DVDC_NO_PARAM_NAMES
endif
ifeq ($(PRESET),planar3)
  CFLAGS += -DVDC_PRESET_PLANAR3
else ifneq ($(PRESET),)
  $(error unknown PRESET $(PRESET): empty or planar3)
endif
# SCALAR: float (the default), or fixed: vdc_real = Q31.32 (vdc_qreal.h, -DVDC_REAL_Q; the planar3 preset). The
# law's sources and the replay program are then compiled as C++20, each through a wrapper that keeps its
# functions' C linkage (as the host's vdc_q3), with vdc_qreal.cpp's integer operations and without
# vdc_fastmath.c (float only); the platform code stays C. No floating point is left (timing.float_in_image).
SCALAR ?= float
CXX := arm-none-eabi-g++
ifeq ($(SCALAR),fixed)
  ifneq ($(PRESET),planar3)
    $(error SCALAR=fixed needs PRESET=planar3)
  endif
  CFLAGS += -DVDC_REAL_Q
  CXXFLAGS = $(filter-out -std=c99,$(CFLAGS)) -std=c++20 -fno-exceptions -fno-rtti -fno-threadsafe-statics \
             -fno-use-cxa-atexit
  # compile $(1) as C++ with C linkage: $(call cxx_c,SOURCE,OBJECT,FLAGS)
  cxx_c = printf '/* %s as C++ */\nextern "C" {\n\#include "%s"\n}\n' $(1) $(abspath $(1)) | \
          $(CXX) $(CXXFLAGS) $(3) -MMD -MP -MF $(2:.o=.d) -MT $(2) -x c++ -c - -o $(2)
else ifneq ($(SCALAR),float)
  $(error unknown SCALAR $(SCALAR): float or fixed)
endif
LDFLAGS := $(CPU) -nostartfiles -specs=nano.specs -specs=nosys.specs -Wl,--gc-sections -T$(BOARD).ld
ifeq ($(SCALAR),fixed)
LIBSRC := $(filter-out %/vdc_fastmath.c,$(wildcard $(ROOT)/firmware/src/*.c)) $(ROOT)/firmware/src/vdc_qreal.cpp
else
LIBSRC := $(wildcard $(ROOT)/firmware/src/*.c)
endif
APPSRC := startup.c platform_mps2.c $(COMMON)/crt0.c $(COMMON)/plat_common.c $(COMMON)/plat_semihost.c \
          $(COMMON)/semihost.c

POSIX := $(ROOT)/firmware/platform/posix
CANGEN := $(ROOT)/build/can
LCMGEN := $(ROOT)/build/lcm/c
.DEFAULT_GOAL := all
include $(COMMON)/lcm_core.mk
# the processor-in-the-loop image: the POSIX controller's portable core and CAN code, and the
# DIAG/LINK encoders of lcm-gen (PIL_DIAG: written to the host over semihosting, outside the counted work)
PILCOMMON := $(COMMON)/main_pil.c $(COMMON)/crt0.c $(COMMON)/plat_common.c $(COMMON)/plat_semihost.c $(COMMON)/semihost.c $(POSIX)/app.c $(POSIX)/app_msgs.c \
          $(POSIX)/can_rx.c $(POSIX)/can_crc.c $(POSIX)/params_file.c $(POSIX)/param_rx.c $(POSIX)/param_app.c $(POSIX)/sha256.c $(CANGEN)/dualarm_vdc.c \
          $(LCMGEN)/dualarm_diagnostics_t.c $(LCMGEN)/dualarm_link_status_t.c
PILFLAGS := -DPIL_DIAG -I$(POSIX) -I$(CANGEN) -I$(LCMGEN) -I$(OUT)/lcm_include
PILSRC := startup.c platform_mps2.c uart_cmsdk.c pil_link_mps2.c flash_nor_ram.c $(COMMON)/flash_store.c $(PILCOMMON)

.PHONY: all pil qbench
all: $(OUT)/replay.elf $(OUT)/replay_prof.elf
pil: $(OUT)/pil.elf
# the cost of the Q-format operations (vdc_q.h) on the target
qbench: $(OUT)/qbench.elf
QBSRC := startup.c platform_mps2.c $(COMMON)/crt0.c $(COMMON)/plat_common.c $(COMMON)/plat_semihost.c \
         $(COMMON)/semihost.c main_qbench.c

ifeq ($(SCALAR),fixed)
$(OUT)/lib/%.o: $(ROOT)/firmware/src/%.c | $(OUT)/lib
	$(call cxx_c,$<,$@,$(LIB_OPT) $(FILE_OPT) -Wconversion -Wno-sign-conversion)
$(OUT)/lib_prof/%.o: $(ROOT)/firmware/src/%.c | $(OUT)/lib_prof
	$(call cxx_c,$<,$@,$(LIB_OPT) $(FILE_OPT) -DVDC_PROFILE)
$(OUT)/lib/%.o: $(ROOT)/firmware/src/%.cpp | $(OUT)/lib
	$(CXX) $(CXXFLAGS) $(LIB_OPT) $(FILE_OPT) -Wconversion -Wno-sign-conversion -MMD -MP -c $< -o $@
$(OUT)/lib_prof/%.o: $(ROOT)/firmware/src/%.cpp | $(OUT)/lib_prof
	$(CXX) $(CXXFLAGS) $(LIB_OPT) $(FILE_OPT) -DVDC_PROFILE -MMD -MP -c $< -o $@
# the replay program, also as C++ (it builds the law's inputs)
$(OUT)/main_replay.o: main_replay.c $(DATA) | $(OUT)/lib
	$(call cxx_c,main_replay.c,$@,)
$(OUT)/main_replay_prof.o: main_replay.c $(DATA) | $(OUT)/lib
	$(call cxx_c,main_replay.c,$@,-DVDC_PROFILE)
REPLAY_MAIN := $(OUT)/main_replay.o
REPLAY_MAIN_PROF := $(OUT)/main_replay_prof.o
else
$(OUT)/lib/%.o: $(ROOT)/firmware/src/%.c | $(OUT)/lib
	$(CC) $(CFLAGS) $(LIB_OPT) $(FILE_OPT) -Wconversion -Wno-sign-conversion -MMD -MP -c $< -o $@
$(OUT)/lib_prof/%.o: $(ROOT)/firmware/src/%.c | $(OUT)/lib_prof
	$(CC) $(CFLAGS) $(LIB_OPT) $(FILE_OPT) -DVDC_PROFILE -MMD -MP -c $< -o $@
REPLAY_MAIN := main_replay.c
REPLAY_MAIN_PROF := main_replay.c
endif
# the VDC recursions' own levels in the default build (opt.mk)
$(eval $(call link_opt,$(OUT)/lib))
$(eval $(call link_opt,$(OUT)/lib_prof))
$(call file_opts,$(OUT)/lib)
$(call file_opts,$(OUT)/lib_prof)
$(OUT)/lib $(OUT)/lib_prof:
	mkdir -p $@

LIBOBJ := $(patsubst $(ROOT)/firmware/src/%.cpp,$(OUT)/lib/%.o,$(patsubst $(ROOT)/firmware/src/%.c,$(OUT)/lib/%.o,$(LIBSRC)))
PROFOBJ := $(patsubst $(ROOT)/firmware/src/%.cpp,$(OUT)/lib_prof/%.o,$(patsubst $(ROOT)/firmware/src/%.c,$(OUT)/lib_prof/%.o,$(LIBSRC)))
# defined above this line, so that a change of the flags rebuilds the objects
$(LIBOBJ) $(PROFOBJ): Makefile $(COMMON)/opt.mk

-include $(LIBOBJ:.o=.d) $(PROFOBJ:.o=.d)

$(OUT)/replay.elf: $(LIBOBJ) $(APPSRC) $(REPLAY_MAIN) $(DATA) $(BOARD).ld $(COMMON)/platform.h Makefile
	$(CC) $(CFLAGS) $(APPSRC) $(REPLAY_MAIN) $(DATA) $(LIBOBJ) $(LDFLAGS) -Wl,-Map=$(OUT)/replay.map -Wl,--print-memory-usage -lm -o $@ > $(OUT)/replay.memory
	$(SIZE) $(LIBOBJ) > $(OUT)/lib.size
$(OUT)/replay_prof.elf: $(PROFOBJ) $(APPSRC) $(REPLAY_MAIN_PROF) $(DATA) $(BOARD).ld $(COMMON)/platform.h Makefile
	$(CC) $(CFLAGS) -DVDC_PROFILE $(APPSRC) $(REPLAY_MAIN_PROF) $(DATA) $(PROFOBJ) $(LDFLAGS) -lm -o $@
$(OUT)/qbench.elf: $(OUT)/lib/vdc_q.o $(QBSRC) $(ROOT)/firmware/include/vdc/vdc_q_inline.h $(BOARD).ld $(COMMON)/platform.h Makefile
	$(CC) $(CFLAGS) $(QBSRC) $(OUT)/lib/vdc_q.o $(LDFLAGS) -o $@
ifeq ($(SCALAR),fixed)
# the fixed-point PIL image: the sources that compute with vdc_real (the core, its messages, the CAN decode and
# encode, the parameter path) compiled as C++ with C linkage, the rest (UARTs, flash, CRC, SHA-256, the
# generated codecs) as C; no floating-point operation is left (timing.float_in_image on pil.elf)
PIL_CXX := $(COMMON)/main_pil.c $(POSIX)/app.c $(POSIX)/app_msgs.c $(POSIX)/can_rx.c $(POSIX)/params_file.c \
           $(POSIX)/param_rx.c $(POSIX)/param_app.c
PIL_C := $(filter-out $(PIL_CXX),$(PILSRC))
PIL_CXX_OBJ := $(patsubst %.c,$(OUT)/pil_cxx/%.o,$(notdir $(PIL_CXX)))
$(OUT)/pil_cxx:
	mkdir -p $@
define pil_cxx_rule
$(OUT)/pil_cxx/$(notdir $(1:.c=.o)): $(1) $(LCM_CORE_COPY) Makefile | $(OUT)/pil_cxx
	$$(call cxx_c,$(1),$$@,$(PILFLAGS) -Wno-missing-field-initializers)
endef
$(foreach f,$(PIL_CXX),$(eval $(call pil_cxx_rule,$(f))))
-include $(PIL_CXX_OBJ:.o=.d)
$(OUT)/pil.elf: $(LIBOBJ) $(PIL_CXX_OBJ) $(PIL_C) $(LCM_CORE_COPY) $(BOARD).ld $(COMMON)/platform.h $(COMMON)/pil_link.h $(COMMON)/flash_store.h flash_nor_ram.h uart_cmsdk.h Makefile
	$(CC) $(CFLAGS) $(PILFLAGS) $(PIL_C) $(PIL_CXX_OBJ) $(LIBOBJ) $(LDFLAGS) -Wl,-Map=$(OUT)/pil.map -Wl,--print-memory-usage -lm -o $@ > $(OUT)/pil.memory
else
$(OUT)/pil.elf: $(LIBOBJ) $(PILSRC) $(LCM_CORE_COPY) $(BOARD).ld $(COMMON)/platform.h $(COMMON)/pil_link.h $(COMMON)/flash_store.h flash_nor_ram.h uart_cmsdk.h Makefile
	$(CC) $(CFLAGS) $(PILFLAGS) $(PILSRC) $(LIBOBJ) $(LDFLAGS) -Wl,-Map=$(OUT)/pil.map -Wl,--print-memory-usage -lm -o $@ > $(OUT)/pil.memory
endif
