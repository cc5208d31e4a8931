# The STM32F405 port. Register definitions come from the part's SVD (build/svd/stm32f40x.h,
# made by the top-level Makefile's svd-header rule), the bxCAN filter identifiers from the DBC
# (build/can/dbc_rx_ids.h); nothing generated is committed.
#   make -C firmware/targets/stm32f405 OUT=../../../build/fw/stm32f405 pil pil-tick board
# Images:
#   pil.elf       QEMU netduinoplus2: lockstep PIL over USART1/USART2 (slcan), semihosting console and DIAG
#   pil_tick.elf  the same, the law run at TIM2's 1 kHz tick on the newest state (real-time mode)
#   board.elf     a board: bxCAN CAN1/CAN2 at 1 Mbit/s, TIM2 tick, console on USART3 (no semihosting);
#                 board.bin for st-flash. Not run: QEMU models no bxCAN (docs/targets.md)
OUT ?= ../../../build/fw/stm32f405
CONTRACT ?= off
ROOT := ../../..
COMMON := ../common
POSIX := $(ROOT)/firmware/platform/posix
CANGEN := $(ROOT)/build/can
LCMGEN := $(ROOT)/build/lcm/c
SVD_H := $(ROOT)/build/svd/stm32f40x.h
CC := arm-none-eabi-gcc
OBJCOPY := arm-none-eabi-objcopy
.DEFAULT_GOAL := all
include $(COMMON)/lcm_core.mk
# the library's optimisation flags, shared with the Cortex-M images (the default preset: -O2, the VDC recursions at their own levels)
PRESET :=
include $(COMMON)/opt.mk

CPU := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
CFLAGS := $(CPU) $(OPT) -std=c99 -ffp-contract=$(CONTRACT) -fno-math-errno -ffunction-sections -fdata-sections \
          -Wall -Wextra -Werror -Wdouble-promotion -I$(ROOT)/firmware/include -I$(ROOT)/firmware/src -I. -I$(COMMON) \
          -I$(dir $(SVD_H)) -I$(POSIX) -I$(CANGEN)
# as the Cortex-M images: the parameter names stay on the host (PARAM_NAMES=1 keeps them)
PARAM_NAMES ?= 0
ifneq ($(PARAM_NAMES),1)
  CFLAGS += -DVDC_NO_PARAM_NAMES
endif
LDFLAGS := $(CPU) -nostartfiles -specs=nano.specs -specs=nosys.specs -Wl,--gc-sections -L.
# QEMU 7.2's netduinoplus2 has no CCM RAM: the QEMU images put that region in its SRAM (stm32f405_qemu.ld)
LD_QEMU := -Tstm32f405_qemu.ld
LD_BOARD := -Tstm32f405.ld
LIBSRC := $(wildcard $(ROOT)/firmware/src/*.c)
LIBOBJ := $(patsubst $(ROOT)/firmware/src/%.c,$(OUT)/lib/%.o,$(LIBSRC))
# a change of the flags rebuilds the objects
$(LIBOBJ): Makefile $(COMMON)/opt.mk

DRIVERS := startup.c $(COMMON)/crt0.c platform_stm32.c clock.c gpio.c usart.c timers.c flash_f4.c flash_store_f4.c $(COMMON)/flash_store.c
CORE := $(COMMON)/main_pil.c $(COMMON)/plat_common.c $(POSIX)/app.c $(POSIX)/can_rx.c $(POSIX)/can_crc.c \
        $(POSIX)/params_file.c $(POSIX)/param_rx.c $(POSIX)/param_app.c $(POSIX)/sha256.c $(CANGEN)/dualarm_vdc.c
QEMU_SRC := $(DRIVERS) pil_link_usart.c $(COMMON)/plat_semihost.c $(COMMON)/semihost.c $(CORE) $(POSIX)/app_msgs.c \
            $(LCMGEN)/dualarm_diagnostics_t.c $(LCMGEN)/dualarm_link_status_t.c
QEMU_FLAGS := -DPIL_DIAG -I$(LCMGEN) -I$(OUT)/lcm_include
BOARD_SRC := $(DRIVERS) pil_link_can.c bxcan.c $(CORE)
BOARD_FLAGS := -DCONSOLE_USART3 -DPIL_LINK_CAN -DPIL_TICK
HDRS := $(wildcard *.h) $(COMMON)/platform.h $(COMMON)/pil_link.h $(SVD_H) $(wildcard *.ld) Makefile

.PHONY: all pil pil-tick board
all: pil pil-tick board
pil: $(OUT)/pil.elf
pil-tick: $(OUT)/pil_tick.elf
board: $(OUT)/board.elf

$(SVD_H) $(CANGEN)/dbc_rx_ids.h:
	$(MAKE) -C $(ROOT) svd-header can-codec

$(OUT)/lib/%.o: $(ROOT)/firmware/src/%.c | $(OUT)/lib
	$(CC) $(CFLAGS) $(LIB_OPT) $(FILE_OPT) -Wconversion -Wno-sign-conversion -MMD -MP -c $< -o $@
$(eval $(call link_opt,$(OUT)/lib))
$(OUT)/lib:
	mkdir -p $@
-include $(LIBOBJ:.o=.d)


$(OUT)/pil.elf: $(LIBOBJ) $(QEMU_SRC) $(HDRS) $(LCM_CORE_COPY)
	$(CC) $(CFLAGS) $(QEMU_FLAGS) $(QEMU_SRC) $(LIBOBJ) $(LDFLAGS) $(LD_QEMU) -Wl,-Map=$(OUT)/pil.map -Wl,--print-memory-usage -lm -o $@ > $(OUT)/pil.memory
$(OUT)/pil_tick.elf: $(LIBOBJ) $(QEMU_SRC) $(HDRS) $(LCM_CORE_COPY)
	$(CC) $(CFLAGS) $(QEMU_FLAGS) -DPIL_TICK $(QEMU_SRC) $(LIBOBJ) $(LDFLAGS) $(LD_QEMU) -lm -o $@ > $(OUT)/pil_tick.memory
$(OUT)/board.elf: $(LIBOBJ) $(BOARD_SRC) $(HDRS) $(CANGEN)/dbc_rx_ids.h
	$(CC) $(CFLAGS) $(BOARD_FLAGS) $(BOARD_SRC) $(LIBOBJ) $(LDFLAGS) $(LD_BOARD) -Wl,-Map=$(OUT)/board.map -Wl,--print-memory-usage -lm -o $@ > $(OUT)/board.memory
	$(OBJCOPY) -O binary $@ $(OUT)/board.bin
