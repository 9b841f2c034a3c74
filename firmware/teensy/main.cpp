// The thin Teensy 4.0 layer: USB serial in and out, the step/dir pins of the 9 sliding tables, the
// end-stop switches, the valve pin, and a fixed 1 kHz tick around the portable core (../core). Build and
// flash it with PlatformIO (../platformio.ini): `pio run -e teensy40 -t upload`.
#include <Arduino.h>

#include "../core/device.hpp"
#include "pins.h"

namespace {

ckm::Device device;

// STATUS and ACK frames go out only when the USB buffer has room: the firmware never blocks on a PC
// that stopped reading (the PC counts the status frames it missed by their sequence numbers).
class UsbSink final : public ckm::FrameSink {
 public:
  void send(const uint8_t* frame, size_t n) override {
    if (Serial.availableForWrite() >= static_cast<int>(n)) Serial.write(frame, n);
  }
};
UsbSink usb;

// The step generator: a 40 kHz timer moves each motor one step towards its target (80 mm/s at 400
// steps/mm is 32 kHz). Targets are written by the tick, positions only by the interrupt.
IntervalTimer step_timer;
volatile int32_t step_target[ckm::kNumSliders];
volatile int32_t step_position[ckm::kNumSliders];

void step_interrupt() {
  bool any = false;
  for (int i = 0; i < ckm::kNumSliders; ++i) {
    const int32_t d = step_target[i] - step_position[i];
    if (d == 0) continue;
    digitalWriteFast(pins::kDir[i], (d > 0) != pins::kInvertDir[i]);
    digitalWriteFast(pins::kStep[i], HIGH);
    step_position[i] += d > 0 ? 1 : -1;
    any = true;
  }
  if (any) {
    delayNanoseconds(2000);  // the drivers' minimum step pulse
    for (int i = 0; i < ckm::kNumSliders; ++i) digitalWriteFast(pins::kStep[i], LOW);
  }
}

// The end-stop switches, as the core reads them (closed: LOW, bit i for slider i). The core homes on
// them, and stops everything (latched ESTOP) when one closes while its table moves towards it.
uint16_t end_stops() {
  uint16_t closed = 0;
  for (int i = 0; i < ckm::kNumSliders; ++i) {
    if (digitalReadFast(pins::kEndStop[i]) == LOW) closed = static_cast<uint16_t>(closed | 1u << i);
  }
  return closed;
}

uint32_t last_tick_us = 0;
double origin_seen[ckm::kNumSliders] = {};

}  // namespace

void setup() {
  for (int i = 0; i < ckm::kNumSliders; ++i) {
    pinMode(pins::kStep[i], OUTPUT);
    pinMode(pins::kDir[i], OUTPUT);
    pinMode(pins::kEndStop[i], INPUT_PULLUP);
  }
  pinMode(pins::kDriverEnable, OUTPUT);
  digitalWriteFast(pins::kDriverEnable, HIGH);  // drivers off until ENABLE
  pinMode(pins::kValve, OUTPUT);
  Serial.begin(0);  // USB: the baud rate is ignored
  step_timer.begin(step_interrupt, 25);
  last_tick_us = micros();
}

void loop() {
  const uint32_t now_us = micros();
  if (now_us - last_tick_us < 1000) return;  // the fixed 1 kHz tick
  const double dt = (now_us - last_tick_us) * 1e-6;
  last_tick_us = now_us;
  const double now = now_us * 1e-6;
  uint8_t buffer[256];
  int n = 0;
  while (Serial.available() > 0 && n < static_cast<int>(sizeof buffer)) buffer[n++] = Serial.read();
  if (n > 0) device.receive(buffer, static_cast<size_t>(n), now, usb);
  device.set_end_stops(end_stops());
  device.step(now, dt, usb);
  noInterrupts();
  for (int i = 0; i < ckm::kNumSliders; ++i) {
    if (device.origin()[i] != origin_seen[i]) {  // homing or ZERO moved the zero: re-base the counter
      origin_seen[i] = device.origin()[i];
      step_position[i] = device.target_steps(i);
    }
    step_target[i] = device.target_steps(i);
  }
  interrupts();
  digitalWriteFast(pins::kDriverEnable, device.driving() ? LOW : HIGH);
  digitalWriteFast(pins::kValve, device.valve_open() ? HIGH : LOW);
}
