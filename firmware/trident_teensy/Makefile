# Host build of the firmware core: unit tests, the pty program trident_fw_host, and the
# shared library with a C ABI that the emulator (trident_emulator) loads.
#   make                 build them into $(BUILD)
#   make lib             only $(BUILD)/libtrident_fw.so
#   make test VECTORS=.. run the unit tests (protocol vectors from VECTORS)
# The board build is Teensyduino or PlatformIO (see README.md), not this file.
BUILD ?= build
CXX ?= g++
CXXFLAGS ?= -std=c++17 -O1 -Wall -Wextra -Werror -Wshadow
# The Teensy 3.5 FPU is single precision: a silent double in the core would be slow there.
CORE_FLAGS := -Wdouble-promotion
CPPFLAGS += -MMD -MP
VECTORS ?= ../../docs/protocol_vectors.txt

CORE_SRC := $(wildcard src/core/*.cpp)
TEST_SRC := $(wildcard test/*.cpp)
HOST_SRC := $(wildcard host/*.cpp)
CORE_OBJ := $(CORE_SRC:%.cpp=$(BUILD)/%.o)
TEST_OBJ := $(TEST_SRC:%.cpp=$(BUILD)/%.o)
HOST_OBJ := $(HOST_SRC:%.cpp=$(BUILD)/%.o)

.PHONY: all lib test bench check-board cross qemu-test qemu-bench clean
all: $(BUILD)/core_tests $(BUILD)/trident_fw_host $(BUILD)/libtrident_fw.so check-board
lib: $(BUILD)/libtrident_fw.so

# Position-independent objects of the same sources, for the shared library.
PIC_OBJ := $(CORE_SRC:%.cpp=$(BUILD)/pic/%.o) $(BUILD)/pic/capi/trident_fw_capi.o
$(BUILD)/libtrident_fw.so: $(PIC_OBJ)
	$(CXX) $(CXXFLAGS) -shared -o $@ $^
$(BUILD)/pic/src/%.o: CXXFLAGS += $(CORE_FLAGS)
$(BUILD)/pic/%.o: %.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -fPIC -c -o $@ $<

$(BUILD)/libtrident_core.a: $(CORE_OBJ)
	$(AR) rcs $@ $^

$(BUILD)/core_tests: $(TEST_OBJ) $(BUILD)/libtrident_core.a
	$(CXX) $(CXXFLAGS) -o $@ $^

$(BUILD)/trident_fw_host: $(HOST_OBJ) $(BUILD)/libtrident_core.a
	$(CXX) $(CXXFLAGS) -o $@ $^ -lutil

$(BUILD)/src/%.o: CXXFLAGS += $(CORE_FLAGS)
$(BUILD)/%.o: %.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c -o $@ $<

test: $(BUILD)/core_tests
	$(BUILD)/core_tests --vectors=$(VECTORS)

# Tick cost on this machine against same-run baselines (optimised like the board build).
bench: bench/bench_tick.cpp $(CORE_SRC)
	@mkdir -p $(BUILD)
	$(CXX) -std=c++17 -O2 -o $(BUILD)/bench_tick $^
	$(BUILD)/bench_tick

# The sketch against declarations of the Teensyduino API it uses (test/board_stub): catches a
# broken board layer on machines without the Teensy toolchain. Compiles only, links nothing.
check-board: $(BUILD)/board.ok
$(BUILD)/board.ok: trident_teensy.ino $(wildcard src/core/*.h) $(wildcard test/board_stub/*.h)
	@mkdir -p $(BUILD)
	$(CXX) -std=c++17 -Wall -Wextra -Werror -fsyntax-only -Itest/board_stub -x c++ $<
	@touch $@

# The core for the board's CPU: Teensy 3.5 = MK64FX512, Cortex-M4F, single-precision FPU
# (a double in the 1 kHz path would be emulated in software: -Wdouble-promotion -Werror).
# Reports code and RAM against the chip's 512 KB flash and 192 KB RAM. Needs Debian's
# gcc-arm-none-eabi, libnewlib-arm-none-eabi, libstdc++-arm-none-eabi-newlib.
ARM_CXX ?= arm-none-eabi-g++
ARM_SIZE ?= arm-none-eabi-size
ARM_FLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -std=c++17 -Os \
  -ffunction-sections -fdata-sections -fno-exceptions -fno-rtti -Wall -Wextra -Werror \
  -Wshadow -Wdouble-promotion
ARM_OBJ := $(CORE_SRC:%.cpp=$(BUILD)/arm/%.o) $(BUILD)/arm/arm/size_main.o
# The tests compare against double expectations on purpose: only the core must be float-clean.
ARM_TEST_FLAGS := $(filter-out -std=c++17 -Wdouble-promotion -fno-exceptions -fno-rtti,$(ARM_FLAGS)) \
  -std=gnu++17
$(BUILD)/arm/test/%.o: test/%.cpp
	@mkdir -p $(dir $@)
	$(ARM_CXX) $(CPPFLAGS) $(ARM_TEST_FLAGS) -c -o $@ $<
$(BUILD)/arm/%.o: %.cpp
	@mkdir -p $(dir $@)
	$(ARM_CXX) $(CPPFLAGS) $(ARM_FLAGS) -c -o $@ $<
$(BUILD)/arm/trident_core.elf: $(ARM_OBJ)
	$(ARM_CXX) $(ARM_FLAGS) --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections -o $@ $^
# The core's unit tests on an emulated Cortex-M4F (QEMU mps2-an386, semihosting for output,
# files and exit status): float32 behaviour checked on the real instruction set.
QEMU ?= qemu-system-arm
ARM_TEST_OBJ := $(CORE_SRC:%.cpp=$(BUILD)/arm/%.o) $(TEST_SRC:%.cpp=$(BUILD)/arm/%.o) \
  $(BUILD)/arm/arm/mps2_startup.o
$(BUILD)/arm/core_tests.elf: $(ARM_TEST_OBJ) arm/mps2_an386.ld
	$(ARM_CXX) $(ARM_FLAGS) --specs=rdimon.specs -Tarm/mps2_an386.ld -Wl,--gc-sections \
	  -o $@ $(ARM_TEST_OBJ)
qemu-test: $(BUILD)/arm/core_tests.elf
	$(QEMU) -machine mps2-an386 -nographic -monitor none -serial none \
	  -semihosting-config enable=on,target=native,arg=core_tests,arg=--vectors=$(VECTORS) \
	  -kernel $<
# Instructions per control tick on the board's CPU (QEMU -icount: 1 instruction = 1 ns).
$(BUILD)/arm/tick_count.elf: $(CORE_SRC:%.cpp=$(BUILD)/arm/%.o) $(BUILD)/arm/arm/tick_count.o \
  $(BUILD)/arm/arm/mps2_startup.o arm/mps2_an386.ld
	$(ARM_CXX) $(ARM_FLAGS) --specs=rdimon.specs -Tarm/mps2_an386.ld -Wl,--gc-sections -o $@ \
	  $(filter %.o,$^)
qemu-bench: $(BUILD)/arm/tick_count.elf
	$(QEMU) -machine mps2-an386 -nographic -monitor none -serial none -icount shift=0 \
	  -semihosting-config enable=on,target=native -kernel $<
cross: $(BUILD)/arm/trident_core.elf
	@$(ARM_SIZE) $<
	@$(ARM_SIZE) $< | awk 'NR == 2 { printf "flash %d B = %.1f %% of 512 KB, RAM %d B = %.1f %% of 192 KB\n", $$1 + $$2, ($$1 + $$2) / 5242.88, $$2 + $$3, ($$2 + $$3) / 1966.08 }'

clean:
	rm -rf $(BUILD)

-include $(CORE_OBJ:.o=.d) $(TEST_OBJ:.o=.d) $(HOST_OBJ:.o=.d) $(PIC_OBJ:.o=.d) \
  $(ARM_OBJ:.o=.d)
