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
target-report: $(STAMP) firmware-m4
	$(PY) -m pamgen.firmware_c.tools.target_report --build $(FW_BUILD) $(REPORT_ARGS)

deps-embedded:
	$(SUDO) apt-get update -qq
	$(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
		$(EMBEDDED_PKGS)

firmware-clean:
	rm -rf $(FW_BUILD)
