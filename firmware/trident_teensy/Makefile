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

.PHONY: all lib test bench check-board clean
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

clean:
	rm -rf $(BUILD)

-include $(CORE_OBJ:.o=.d) $(TEST_OBJ:.o=.d) $(HOST_OBJ:.o=.d) $(PIC_OBJ:.o=.d)
