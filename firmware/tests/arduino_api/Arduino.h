// Declarations of the few Teensyduino functions the Teensy layer calls, so that the PC can check that
// teensy/main.cpp compiles against them (`make -C firmware teensy-check`). Not an implementation: nothing
// here is linked or run; the real ones come with the Teensy core when PlatformIO builds the firmware.
#pragma once

#include <stddef.h>
#include <stdint.h>

constexpr uint8_t HIGH = 1, LOW = 0, OUTPUT = 1, INPUT_PULLUP = 2;

void pinMode(uint8_t pin, uint8_t mode);
void digitalWriteFast(uint8_t pin, uint8_t value);
uint8_t digitalReadFast(uint8_t pin);
uint32_t micros();
void delayNanoseconds(uint32_t ns);
void noInterrupts();
void interrupts();

class usb_serial_class {
 public:
  void begin(long baud);
  int available();
  int availableForWrite();
  int read();
  size_t write(const uint8_t* data, size_t n);
};
extern usb_serial_class Serial;

class IntervalTimer {
 public:
  bool begin(void (*function)(), unsigned int microseconds);
};
