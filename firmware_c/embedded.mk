# firmware_c/embedded.mk: the firmware around the generated controller, for the host (POSIX) and
# for a Cortex-M4F (bare metal, QEMU mps2-an386), processor-in-the-loop and the target report.
# Included from the top Makefile (variables PY, VENV, STAMP, BUILD). See docs/embedded.md.
#
#   make firmware-host    host firmware, double and float     -> build/firmware/host-*/pamfw
#   make firmware-m4      Cortex-M4F images (float, hard FP)  -> build/firmware/m4/*.elf
#                         (pil: fig5; bench: per-sample cost; paths: every path of the step,
#                         forced by injected faults; plans: the planner over a file of cases)
#   make pil              golden vectors + fig5 closed loop on the emulated M4F vs the host
#                         (pamgen.verify.pil; it builds the golden-vector runner of
#                         `pamgen vectors` for the M4F itself, with the flags below)
#   make target-report    flash/RAM, worst-case stack, instructions per step, CPU load
#   make deps-embedded    install the Debian cross toolchain and QEMU

FW        := firmware_c
GEN       := generated
FW_BUILD  := $(BUILD)/firmware
FW_STRICT := -std=c99 -Wall -Wextra -Wpedantic -Wconversion -Wdouble-promotion -Wshadow -Werror

EMBEDDED_PKGS := gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

GEN_SRC   := $(sort $(wildcard $(GEN)/*.c))
GEN_HDR   := $(wildcard $(GEN)/*.h)
FW_CORE   := $(FW)/app/loop.c $(FW)/hal/hal_sim.c $(FW)/app/fig5_main.c
FW_HDR    := $(wildcard $(FW)/app/*.h $(FW)/hal/*.h $(FW)/port/*/*.h)
FW_INC    := -I$(GEN) -I$(FW)/app -I$(FW)/hal

# ---------------------------------------------------------------- host (POSIX) port
HOST_SRC  := $(FW_CORE) $(FW)/port/posix/timebase.c $(GEN_SRC)
HOST_OPT  ?= -O2

.PHONY: firmware firmware-host firmware-host-ulp firmware-m4 pil target-report deps-embedded \
        firmware-clean

firmware: firmware-host firmware-m4

firmware-host: $(FW_BUILD)/host-double/pamfw $(FW_BUILD)/host-float/pamfw

$(FW_BUILD)/host-double/pamfw: $(HOST_SRC) $(GEN_HDR) $(FW_HDR)
	@mkdir -p $(@D)
	$(CC) $(FW_STRICT) $(HOST_OPT) $(FW_INC) $(HOST_SRC) -o $@ -lm

$(FW_BUILD)/host-float/pamfw: $(HOST_SRC) $(GEN_HDR) $(FW_HDR)
	@mkdir -p $(@D)
	$(CC) $(FW_STRICT) $(HOST_OPT) -DPAM_USE_FLOAT $(FW_INC) $(HOST_SRC) -o $@ -lm

# host float builds whose tanhf/powf results are all moved by one ulp (test/ulp_wrap.c): how
# far a different libm can move the closed loop, the basis of the PIL tolerance
ULP_WRAP := -Wl,--wrap=tanhf,--wrap=powf
firmware-host-ulp: $(FW_BUILD)/host-float-ulp-up/pamfw $(FW_BUILD)/host-float-ulp-random/pamfw

$(FW_BUILD)/host-float-ulp-up/pamfw: $(HOST_SRC) $(FW)/test/ulp_wrap.c $(GEN_HDR) $(FW_HDR)
	@mkdir -p $(@D)
	$(CC) $(FW_STRICT) $(HOST_OPT) -DPAM_USE_FLOAT -DPAM_ULP_RANDOM=0 $(FW_INC) $(HOST_SRC) \
		$(FW)/test/ulp_wrap.c $(ULP_WRAP) -o $@ -lm

$(FW_BUILD)/host-float-ulp-random/pamfw: $(HOST_SRC) $(FW)/test/ulp_wrap.c $(GEN_HDR) $(FW_HDR)
	@mkdir -p $(@D)
	$(CC) $(FW_STRICT) $(HOST_OPT) -DPAM_USE_FLOAT -DPAM_ULP_RANDOM=1 $(FW_INC) $(HOST_SRC) \
		$(FW)/test/ulp_wrap.c $(ULP_WRAP) -o $@ -lm

# ---------------------------------------------------------------- Cortex-M4F port
# pamgen.firmware_c.tools.fwtools (M4_CC, M4_ARCH, M4_CODEGEN, build_m4_image) builds images
# with the same compiler, architecture and code generation flags (tests/firmware/test_pil.py)
M4_CC     := arm-none-eabi-gcc
M4_DIR    := $(FW_BUILD)/m4
M4_OBJDIR := $(M4_DIR)/obj
M4_PORT   := $(FW)/port/cortex_m4
M4_ARCH   := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
# -fno-math-errno: sqrtf becomes the VSQRT instruction (no errno path); results are unchanged
# (IEEE sqrt is exact). No -ffast-math: the controller's NaN/Inf checks must stay.
M4_CFLAGS := $(FW_STRICT) -O2 $(M4_ARCH) -DPAM_USE_FLOAT -fno-math-errno \
             -ffunction-sections -fdata-sections -fstack-usage -fcallgraph-info=su -MMD -MP \
             $(FW_INC) -I$(M4_PORT)
M4_LDFLAGS := $(M4_ARCH) --specs=rdimon.specs -nostartfiles -T$(M4_PORT)/mps2_an386.ld \
              -Wl,--gc-sections
M4_RT     := $(M4_PORT)/startup.S $(M4_PORT)/crt.c
QEMU_M4   := qemu-system-arm -M mps2-an386 -nographic -icount shift=0,sleep=off

m4obj = $(patsubst %,$(M4_OBJDIR)/%.o,$(basename $(1)))

M4_GEN_OBJ    := $(call m4obj,$(GEN_SRC))
# the generated controller alone keeps the printer's reads at each use and its branches
# (codegen/cflags.py: GCC_CONTROLLER_CODEGEN, the same values, no predicated blocks)
M4_CTRL_CFLAGS := -fno-tree-fre -fno-if-conversion -fno-strict-aliasing
$(call m4obj,$(GEN)/pam_controller.c): M4_CFLAGS += $(M4_CTRL_CFLAGS)
M4_PIL_OBJ    := $(call m4obj,$(M4_RT) $(FW_CORE) $(M4_PORT)/systick.c) $(M4_GEN_OBJ)
M4_BENCH_OBJ  := $(call m4obj,$(M4_RT) $(FW)/app/loop.c $(FW)/hal/hal_sim.c \
                 $(M4_PORT)/bench.c) $(M4_GEN_OBJ)
M4_PATHS_OBJ  := $(call m4obj,$(M4_RT) $(FW)/app/loop.c $(FW)/hal/hal_sim.c \
                 $(M4_PORT)/paths.c) $(M4_GEN_OBJ)
M4_PLANS_OBJ  := $(call m4obj,$(M4_RT) $(M4_PORT)/plans.c) $(M4_GEN_OBJ)
# paths.elf injects sensor faults between the loop and the simulated rig's reads
M4_PATHS_WRAP := -Wl,--wrap=hal_encoder_read,--wrap=hal_pressure_read

firmware-m4: $(M4_DIR)/pil.elf $(M4_DIR)/bench.elf $(M4_DIR)/paths.elf $(M4_DIR)/plans.elf

$(M4_OBJDIR)/%.o: %.c
	@mkdir -p $(@D)
	$(M4_CC) $(M4_CFLAGS) -c $< -o $@

$(M4_OBJDIR)/%.o: %.S
	@mkdir -p $(@D)
	$(M4_CC) $(M4_ARCH) -c $< -o $@

$(M4_DIR)/pil.elf: $(M4_PIL_OBJ) $(M4_PORT)/mps2_an386.ld
	$(M4_CC) $(M4_LDFLAGS) -Wl,-Map=$(@:.elf=.map) $(M4_PIL_OBJ) -lm -o $@

$(M4_DIR)/bench.elf: $(M4_BENCH_OBJ) $(M4_PORT)/mps2_an386.ld
	$(M4_CC) $(M4_LDFLAGS) -Wl,-Map=$(@:.elf=.map) $(M4_BENCH_OBJ) -lm -o $@

$(M4_DIR)/paths.elf: $(M4_PATHS_OBJ) $(M4_PORT)/mps2_an386.ld
	$(M4_CC) $(M4_LDFLAGS) $(M4_PATHS_WRAP) -Wl,-Map=$(@:.elf=.map) $(M4_PATHS_OBJ) -lm -o $@

$(M4_DIR)/plans.elf: $(M4_PLANS_OBJ) $(M4_PORT)/mps2_an386.ld
	$(M4_CC) $(M4_LDFLAGS) -Wl,-Map=$(@:.elf=.map) $(M4_PLANS_OBJ) -lm -o $@

-include $(wildcard $(M4_OBJDIR)/*/*.d $(M4_OBJDIR)/*/*/*.d $(M4_OBJDIR)/*/*/*/*.d)

# ---------------------------------------------------------------- PIL and report
pil: $(STAMP) firmware-host firmware-host-ulp firmware-m4
	$(PY) -m pamgen.verify.pil --build $(FW_BUILD) --generated $(GEN)

# REPORT_ARGS: e.g. --ticks 1500 (measure only the first samples), --no-trace, --plan-cases N
target-report: $(STAMP) firmware-m4 experiments-m4
	$(PY) -m pamgen.firmware_c.tools.target_report --build $(FW_BUILD) --generated $(GEN) \
		$(REPORT_ARGS)

deps-embedded:
	$(SUDO) apt-get update -qq
	$(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
		$(EMBEDDED_PKGS)

firmware-clean:
	rm -rf $(FW_BUILD)

# ---------------------------------------------------------------- identification experiments
# (issue 29) `pamgen experiments` of $(PARAMS) (EXP_FILE: an experiment file, default: every
# key derived) into $(EXP_GEN), with the firmware's experiment loop (app/exp_loop.c) and the
# simulated board on the independent plant (sim/rig/csrc/hal_rig.c), for the Cortex-M4F:
#
#   make experiments-m4 [EXP_FILE=FILE]   -> build/firmware/m4/experiments.elf
#   (EXP_GEN=DIR M4_DIR=DIR: another output and object directory, e.g. for a test)
#   qemu ... -semihosting-config enable=on,target=native,arg=experiments,arg=RIG,arg=LOG ...
#
# The host build of the same sources is pamgen.sim.experiments_run (the chain's).
EXP_GEN   := $(BUILD)/experiments
EXP_FILE  ?=
EXP_C     := $(EXP_GEN)/pam_experiments.c
EXP_APP   := sim/rig/csrc/exp_sim_main.c sim/rig/csrc/hal_rig.c sim/rig/csrc/pam_rig.c \
             $(FW)/app/exp_loop.c
M4_EXP_OBJ := $(call m4obj,$(M4_RT) $(EXP_APP) $(M4_PORT)/systick.c $(EXP_C)) $(M4_GEN_OBJ)

.PHONY: experiments experiments-m4

experiments: $(EXP_C)

# regenerated when the parameter or experiment file (or the choice of them: EXP_CHOICE) or a
# generation source changed
EXP_CHOICE := $(BUILD)/.experiments-choice-$(subst /,_,$(EXP_GEN))
$(EXP_CHOICE): FORCE
	@mkdir -p $(@D)
	@echo "$(PARAMS) $(EXP_FILE)" | cmp -s - $@ || echo "$(PARAMS) $(EXP_FILE)" > $@

$(EXP_C): $(STAMP) $(PARAMS) $(EXP_FILE) $(EXP_CHOICE) $(wildcard model/*.py codegen/*.py \
          codegen/runtime/*.c codegen/templates/experiments*.jinja)
	$(PAMGEN) experiments --params $(PARAMS) $(if $(EXP_FILE),--experiments $(EXP_FILE)) \
		--out $(EXP_GEN) --force

.PHONY: FORCE
FORCE:

experiments-m4: $(M4_DIR)/experiments.elf

$(M4_OBJDIR)/sim/rig/csrc/%.o $(M4_OBJDIR)/$(EXP_GEN)/%.o $(M4_OBJDIR)/$(FW)/app/exp_loop.o: \
    M4_CFLAGS += -I$(EXP_GEN) -Isim/rig/csrc
$(M4_OBJDIR)/$(EXP_GEN)/pam_experiments.o $(M4_OBJDIR)/sim/rig/csrc/exp_sim_main.o \
    $(M4_OBJDIR)/sim/rig/csrc/hal_rig.o $(M4_OBJDIR)/$(FW)/app/exp_loop.o: $(EXP_C)

$(M4_DIR)/experiments.elf: $(M4_EXP_OBJ) $(M4_PORT)/mps2_an386.ld
	$(M4_CC) $(M4_LDFLAGS) -Wl,-Map=$(@:.elf=.map) $(M4_EXP_OBJ) -lm -o $@
