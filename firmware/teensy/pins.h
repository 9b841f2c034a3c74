// The Teensy 4.0 pin map: edit it to match your wiring. Each sliding table has a stepper driver
// (step and direction inputs, one shared enable) and an end-stop switch at its home end.
#pragma once

#include <stdint.h>

namespace pins {

// CKM1 L1, L2, L3, CKM2 L1, ... (the order of the set-point's positions).
constexpr uint8_t kStep[9] = {2, 4, 6, 8, 10, 14, 16, 18, 20};
constexpr uint8_t kDir[9] = {3, 5, 7, 9, 11, 15, 17, 19, 21};
constexpr uint8_t kEndStop[9] = {22, 23, 0, 1, 12, 13, 24, 25, 26};  // closed (LOW) at the home end
constexpr uint8_t kDriverEnable = 27;  // LOW enables every driver
constexpr uint8_t kValve = 28;         // HIGH opens the gripper's air valve (through a MOSFET)
constexpr bool kInvertDir[9] = {false, false, false, false, false, false, false, false, false};

}  // namespace pins
