# Reference firmware of a DIY Furuta rig (docs/firmware.md).
#
#   make native   the firmware's logic over the host hardware layer: $(BUILD)/native/furuta_firmware_host
#   make board    Arduino Mega 2560: $(BUILD)/mega2560/furuta_firmware.hex (needs gcc-avr, avr-libc,
#                 arduino-core-avr: `apt-get install gcc-avr avr-libc arduino-core-avr`)
#   make flash PORT=/dev/ttyACM0   write the .hex with avrdude (the Mega's stk500v2 bootloader)
#   make simavr   the board under simulation: $(BUILD)/simavr/furuta_firmware_avr runs the Mega image
#                 under simavr's atmega2560 core (needs `apt-get install libsimavr-dev`)
#
# BUILD defaults to build/ beside this file; `make setup` of the workspace builds both into
# build/firmware/ of the workspace.
BUILD ?= build
ARDUINO_DIR ?= /usr/share/arduino
PORT ?= /dev/ttyACM0

LOGIC := src/protocol.cpp src/device.cpp
HEADERS := $(wildcard src/*.h host/*.h boards/mega2560/*.h)

.PHONY: all native board simavr flash clean
all: native board simavr

# --- native ------------------------------------------------------------------------------------
CXX ?= g++
NATIVE_FLAGS := -std=c++17 -O2 -Wall -Wextra -Wpedantic -Werror -Wconversion -Wno-sign-conversion
NATIVE_SRC := $(LOGIC) host/plant_records.cpp host/hardware_host.cpp host/main_host.cpp

native: $(BUILD)/native/furuta_firmware_host
$(BUILD)/native/furuta_firmware_host: $(NATIVE_SRC) $(HEADERS) Makefile
	@mkdir -p $(dir $@)
	$(CXX) $(NATIVE_FLAGS) -o $@ $(NATIVE_SRC)

# --- Arduino Mega 2560 -------------------------------------------------------------------------
AVR_CORE := $(ARDUINO_DIR)/hardware/arduino/avr/cores/arduino
AVR_VARIANT := $(ARDUINO_DIR)/hardware/arduino/avr/variants/mega
AVR_DIR := $(BUILD)/mega2560
MCU_FLAGS := -mmcu=atmega2560 -DF_CPU=16000000L -DARDUINO=10807 -DARDUINO_AVR_MEGA2560 -DARDUINO_ARCH_AVR
AVR_COMMON := $(MCU_FLAGS) -Os -ffunction-sections -fdata-sections -I$(AVR_CORE) -I$(AVR_VARIANT)
AVR_CXXFLAGS := $(AVR_COMMON) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -fno-rtti
AVR_CFLAGS := $(AVR_COMMON) -std=gnu11
# the project's own code with warnings as errors; the Arduino core as its makers build it
AVR_OWN_FLAGS := -Wall -Wextra -Werror
AVR_OWN_SRC := $(LOGIC) boards/mega2560/hardware_mega2560.cpp boards/mega2560/main_mega2560.cpp
CORE_CPP := $(wildcard $(AVR_CORE)/*.cpp)
CORE_C := $(wildcard $(AVR_CORE)/*.c)
CORE_S := $(wildcard $(AVR_CORE)/*.S)
OWN_OBJ := $(patsubst %.cpp,$(AVR_DIR)/own/%.o,$(AVR_OWN_SRC))
CORE_OBJ := $(patsubst $(AVR_CORE)/%,$(AVR_DIR)/core/%.o,$(CORE_CPP) $(CORE_C) $(CORE_S))

board: $(AVR_DIR)/furuta_firmware.hex
$(AVR_DIR)/own/%.o: %.cpp $(HEADERS) Makefile
	@mkdir -p $(dir $@)
	avr-g++ $(AVR_CXXFLAGS) $(AVR_OWN_FLAGS) -c $< -o $@
# Debian's gcc-avr 5.4 defines DECIMAL_DIG only for C: its float.h leaves it out in C++, where
# the core's WString.cpp wants it (the Arduino IDE's avr-gcc 7 has it)
$(AVR_DIR)/core/%.cpp.o: $(AVR_CORE)/%.cpp
	@mkdir -p $(dir $@)
	avr-g++ $(AVR_CXXFLAGS) -DDECIMAL_DIG=__DECIMAL_DIG__ -w -c $< -o $@
$(AVR_DIR)/core/%.c.o: $(AVR_CORE)/%.c
	@mkdir -p $(dir $@)
	avr-gcc $(AVR_CFLAGS) -w -c $< -o $@
$(AVR_DIR)/core/%.S.o: $(AVR_CORE)/%.S
	@mkdir -p $(dir $@)
	avr-gcc $(MCU_FLAGS) -x assembler-with-cpp -I$(AVR_CORE) -I$(AVR_VARIANT) -c $< -o $@
$(AVR_DIR)/furuta_firmware.elf: $(OWN_OBJ) $(CORE_OBJ)
	avr-gcc -mmcu=atmega2560 -Os -Wl,--gc-sections -o $@ $(OWN_OBJ) $(CORE_OBJ) -lm
$(AVR_DIR)/furuta_firmware.hex: $(AVR_DIR)/furuta_firmware.elf
	avr-objcopy -O ihex -R .eeprom $< $@
	avr-size $<

# --- the Mega under simavr ---------------------------------------------------------------------
# simavr's headers are C written for gcc: the project's warnings stay on, its pedantry off
SIMAVR_FLAGS := -std=c++17 -O2 -Wall -Wextra -Werror -Wno-missing-field-initializers $(shell pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
simavr: $(BUILD)/simavr/furuta_firmware_avr
SIMAVR_SRC := simavr/avr_board.cpp src/protocol.cpp host/plant_records.cpp
$(BUILD)/simavr/furuta_firmware_avr: $(SIMAVR_SRC) $(HEADERS) Makefile
	@mkdir -p $(dir $@)
	$(CXX) $(SIMAVR_FLAGS) -o $@ $(SIMAVR_SRC) -lsimavr

flash: $(AVR_DIR)/furuta_firmware.hex
	avrdude -p atmega2560 -c wiring -P $(PORT) -b 115200 -D -U flash:w:$<:i

clean:
	rm -rf $(BUILD)
