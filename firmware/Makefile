# The firmware core built and tested on the PC, the pty device, and the Cortex-M7 cross-compile check.
#   make -C firmware test    C++ tests of the core (host g++)
#   make -C firmware host    build/ckm-teensy-pc: the core behind a pty, like the Python emulator
#   make -C firmware cross   compile the core for the Teensy 4.0 (needs Debian's gcc-arm-none-eabi)
#   make -C firmware size    the core's code size for the M7
#   make -C firmware teensy-check   teensy/main.cpp compiles against the Teensyduino calls it makes
# Nothing is installed by these targets; `cross` and `size` say what is missing.
CXX ?= g++
CXXFLAGS := -std=c++17 -O2 -Wall -Wextra -Werror -Wshadow -Wconversion -Wno-sign-conversion
BUILD := build
CORE := core/protocol.cpp core/device.cpp
HEADERS := core/protocol.hpp core/device.hpp
ARM := arm-none-eabi-g++
ARMFLAGS := -std=c++17 -Os -mcpu=cortex-m7 -mthumb -mfloat-abi=hard -mfpu=fpv5-d16 -ffunction-sections \
	-fdata-sections -fno-exceptions -fno-rtti -Wall -Wextra -Werror

.PHONY: test host cross size teensy-check clean

$(BUILD):
	mkdir -p $(BUILD)

$(BUILD)/test_core: tests/test_core.cpp $(CORE) $(HEADERS) | $(BUILD)
	$(CXX) $(CXXFLAGS) -o $@ tests/test_core.cpp $(CORE)

$(BUILD)/ckm-teensy-pc: host/pty_main.cpp $(CORE) $(HEADERS) | $(BUILD)
	$(CXX) $(CXXFLAGS) -o $@ host/pty_main.cpp $(CORE) -lutil

test: $(BUILD)/test_core
	./$(BUILD)/test_core

host: $(BUILD)/ckm-teensy-pc

cross: | $(BUILD)
	@command -v $(ARM) >/dev/null || { echo "cross: $(ARM) is missing; on Debian: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-dev"; exit 3; }
	$(ARM) $(ARMFLAGS) -c core/protocol.cpp -o $(BUILD)/protocol.m7.o
	$(ARM) $(ARMFLAGS) -c core/device.cpp -o $(BUILD)/device.m7.o

size: cross
	arm-none-eabi-size $(BUILD)/protocol.m7.o $(BUILD)/device.m7.o

teensy-check:
	$(CXX) -std=c++17 -fsyntax-only -Wall -Wextra -Werror -Itests/arduino_api teensy/main.cpp

clean:
	rm -rf $(BUILD)
