# lcm_coretypes.h alone (header-only), from the LCM the host uses: what the PIL images' DIAG/LINK encoders
# (lcm-gen's C code) need, copied into $(OUT)/lcm_include so that no host header path reaches the
# cross-compiler. Included by the targets' Makefiles (ROOT and OUT set before).
LCM_CORE ?= $(shell $(ROOT)/.venv/bin/python -c "import lcm, pathlib; print(pathlib.Path(lcm.__file__).parents[1] / 'include' / 'lcm' / 'lcm_coretypes.h')" 2>/dev/null)
LCM_CORE_COPY := $(OUT)/lcm_include/lcm/lcm_coretypes.h

$(LCM_CORE_COPY): $(LCM_CORE)
	@test -f "$(LCM_CORE)" || { echo "lcm_coretypes.h not found (make deps first)"; exit 1; }
	mkdir -p $(dir $@) && cp $< $@
