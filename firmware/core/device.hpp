// The firmware's logic, independent of the transport and the pins: bytes in, frames out, time stepped by
// step(). The same code runs on the Teensy 4.0 (firmware/teensy) and, built for the PC, behind a pty
// (firmware/host). It must agree with docs/protocol.md and the Python emulator.
#pragma once

#include <cstddef>
#include <cstdint>

#include "protocol.hpp"

namespace ckm {

struct DeviceConfig {
  double travel = 0.030;           // slider travel either way from home [m]
  double max_velocity = 0.08;      // [m/s]
  double max_acceleration = 2.0;   // [m/s^2]
  double max_jump = 0.02;          // a set-point farther than this from a slider is refused [m]
  double valve_delay = 0.05;       // the pneumatic valve's switching time [s]
  double watchdog = 0.25;          // no valid frame for this long while enabled: stop, latch WATCHDOG [s]
  double status_period = 0.01;     // STATUS every 10 ms, on a fixed schedule [s]
  double steps_per_mm = 400.0;     // lead screw and driver: 200 steps x 4 microsteps / 2 mm lead
};

// Where the device's frames go (the USB serial port, a pty, a test's buffer).
class FrameSink {
 public:
  virtual void send(const uint8_t* frame, size_t n) = 0;

 protected:
  ~FrameSink() = default;
};

class Device {
 public:
  explicit Device(const DeviceConfig& config = DeviceConfig()) : config_(config) {}

  // Handles incoming bytes that arrived at time now [s]; ACK/NAK replies go to sink. Of several
  // set-points in one call (a burst after a stall) only the newest is applied.
  void receive(const uint8_t* data, size_t n, double now, FrameSink& sink);
  // Advances the sliders, the valve and the watchdog by dt [s]; sends STATUS when one is due.
  void step(double now, double dt, FrameSink& sink);

  const double* positions() const { return positions_; }
  const double* targets() const { return targets_; }
  // Stops every slider where it is, disables and latches ESTOP (what the ESTOP command does); for
  // device-side safety inputs such as an end stop hit during motion.
  void emergency_stop();
  // How many HOME commands have been executed (the Teensy layer zeroes its step counters on a change).
  uint32_t home_count() const { return home_count_; }
  // A slider's position in motor steps from home (what the Teensy layer drives the step pins to).
  int32_t target_steps(int i) const;
  bool enabled() const { return enabled_; }
  bool homed() const { return homed_; }
  bool valve_open() const { return valve_open_; }
  uint16_t faults() const { return faults_; }
  uint16_t applied_sequence() const { return applied_sequence_; }
  uint32_t received() const { return received_; }
  uint32_t bad_frames() const { return reader_.bad_frames; }
  const DeviceConfig& config() const { return config_; }

 private:
  void handle_command(const Message& msg, double now, FrameSink& sink);
  void handle_setpoint(const Message& msg, double now);
  void reply(const Message& msg, MsgType type, const uint8_t* tail, size_t n, FrameSink& sink);
  void stop_sliders();

  DeviceConfig config_;
  FrameReader reader_;
  double positions_[kNumSliders] = {};
  double velocities_[kNumSliders] = {};
  double targets_[kNumSliders] = {};
  bool enabled_ = false;
  bool homed_ = false;
  uint16_t faults_ = 0;
  bool valve_command_ = false;
  bool valve_open_ = false;
  bool valve_switching_ = false;
  double valve_switch_at_ = 0.0;
  uint16_t applied_sequence_ = 0;
  bool have_valid_ = false;
  double last_valid_ = 0.0;
  bool have_last_command_ = false;
  uint16_t last_command_sequence_ = 0;
  uint8_t last_reply_[32] = {};
  size_t last_reply_length_ = 0;
  uint16_t status_sequence_ = 0;
  double next_status_ = 0.0;
  uint32_t received_ = 0;
  uint32_t home_count_ = 0;
};

// Sequence a is after b, with 16-bit wrap-around.
bool newer(uint16_t a, uint16_t b);

}  // namespace ckm
