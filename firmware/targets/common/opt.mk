# The library's optimisation flags, one copy for every target Makefile. Set PRESET before
# including; the including Makefile compiles each library object with $(OPT) $(LIB_OPT) $(FILE_OPT).
#
# OPT: -O2 for the default build; the planar3 preset builds with -Os, measured better on both counts there
# (M4F, the paper's scenario: 8,044 against 8,071 instructions per cycle, 26,039 against 29,898 B of linked
# library, the same bits; docs/targets.md). On the spatial form -Os costs more (16,356 against 15,495).
ifeq ($(PRESET),planar3)
  OPT ?= -Os
else
  OPT ?= -O2
endif
# LIB_OPT: no memset/memcpy calls made out of the library's short loops (GCC's loop distribution turns the
# zeroing of a few floats into a call that costs more than the loop: 90 instructions per cycle in the
# output stage, measured). Arithmetic is untouched.
LIB_OPT := -fno-tree-loop-distribute-patterns
# FILE_OPT, per file, measured on the M4F (docs/targets.md), the same bits in every case:
#   vdc_link_spatial.c (the spatial VDC recursions) at -O3: the spatial form 15,495 -> 13,634 instructions per
#     cycle (+1.6 kB of flash);
#   vdc_link.c (the planar recursion) at -Os: the planar form 7,303 -> 7,088 in the default build (-O2 and -O3
#     spill in its backward pass).
# The last -O on the command line is the one GCC takes. Usage, after the objects' directories are known:
#   $(call link_opt,$(OUT)/lib)
define link_opt
ifeq ($(PRESET),)
$(1)/vdc_link_spatial.o: FILE_OPT := -O3
$(1)/vdc_link.o: FILE_OPT := -Os
endif
endef
# FILE_OPTS (for measurements): per-file flags whatever the preset, commas between one file's flags, e.g.
# FILE_OPTS="vdc_ctrl:-O2 vdc_kin:-O3,-fno-inline-functions"
FILE_OPTS ?=
opt_comma := ,
define file_opts
$(foreach fo,$(FILE_OPTS),$(eval $(1)/$(word 1,$(subst :, ,$(fo))).o: FILE_OPT := $(subst $(opt_comma), ,$(word 2,$(subst :, ,$(fo))))))
endef
