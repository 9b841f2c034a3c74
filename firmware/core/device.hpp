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
  // Homing (HOME): each table seeks its end-stop switch at the home end (towards negative positions) at
  // home_fast_speed, backs off home_release, approaches it again at home_slow_speed, takes the switch's
  // closing point as -home_offset and drives to the new zero. A switch that has not closed after the
  // table's whole travel (travel + home_offset) plus home_margin is a latched HOME_FAILED.
  double home_fast_speed = 0.025;  // [m/s]
  double home_slow_speed = 0.004;  // [m/s]
  double home_release = 0.001;     // [m]
  double home_offset = 0.032;      // from the switch's closing point to home [m]
  double home_margin = 0.005;      // [m]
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
  explicit Device(const DeviceConfig& config = DeviceConfig());

  // Handles incoming bytes that arrived at time now [s]; ACK/NAK replies go to sink. Of several
  // set-points in one call (a burst after a stall) only the newest is applied.
  void receive(const uint8_t* data, size_t n, double now, FrameSink& sink);
  // Advances the sliders, the valve and the watchdog by dt [s]; sends STATUS when one is due.
  void step(double now, double dt, FrameSink& sink);

  // The end-stop switches (bit i: slider i's switch is closed), read before each step() by the Teensy
  // layer (or a simulation of the tables).
  void set_end_stops(uint16_t closed) { end_stops_ = closed; }

  const double* positions() const { return positions_; }
  const double* targets() const { return targets_; }
  // Where each slider's zero lies in the frame the device powered up in [m]: it moves when homing or
  // ZERO sets the zero, so position + origin is continuous (the Teensy layer re-bases its step counters
  // on a change; a simulation of the tables finds the physical position from it).
  const double* origin() const { return origin_; }
  // Stops every slider where it is, disables and latches ESTOP (what the ESTOP command does); for
  // device-side safety inputs such as an end stop hit during motion.
  void emergency_stop();
  // A slider's position in motor steps from home (what the Teensy layer drives the step pins to).
  int32_t target_steps(int i) const;
  bool enabled() const { return enabled_; }
  bool homed() const { return homed_; }
  bool homing() const { return homing_; }
  // The stepper drivers are powered: enabled, or homing.
  bool driving() const { return enabled_ || homing_; }
  uint16_t end_stops() const { return end_stops_; }
  // Bit i: slider i's switch failed the last homing.
  uint16_t home_failed() const { return home_failed_; }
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
  void start_homing();
  void home_step();
  void move_to(int i, double target, double speed);
  void fail_homing(int i);
  void set_zero(int i, double position_now);

  enum class HomePhase : uint8_t { kIdle, kLeave, kSeekFast, kBackOff, kSeekSlow, kReturn, kDone };

  DeviceConfig config_;
  FrameReader reader_;
  double positions_[kNumSliders] = {};
  double velocities_[kNumSliders] = {};
  double targets_[kNumSliders] = {};
  double speed_limit_[kNumSliders] = {};
  double origin_[kNumSliders] = {};
  HomePhase phase_[kNumSliders] = {};
  bool settled_[kNumSliders] = {};
  bool enabled_ = false;
  bool homed_ = false;
  bool homing_ = false;
  uint16_t end_stops_ = 0;
  uint16_t home_failed_ = 0;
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
};

// Sequence a is after b, with 16-bit wrap-around.
bool newer(uint16_t a, uint16_t b);

}  // namespace ckm
