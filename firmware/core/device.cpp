#include "device.hpp"

#include <cmath>
#include <cstring>

namespace ckm {

bool newer(uint16_t a, uint16_t b) {
  const uint16_t d = static_cast<uint16_t>(a - b);
  return d != 0 && d < 0x8000;
}

Device::Device(const DeviceConfig& config) : config_(config) {
  for (int i = 0; i < kNumSliders; ++i) speed_limit_[i] = config_.max_velocity;
}

int32_t Device::target_steps(int i) const {
  return static_cast<int32_t>(std::lround(positions_[i] * 1000.0 * config_.steps_per_mm));
}

void Device::receive(const uint8_t* data, size_t n, double now, FrameSink& sink) {
  Message newest;
  bool have_setpoint = false;
  reader_.feed(data, n, [&](const Message& msg) {
    have_valid_ = true;
    last_valid_ = now;
    ++received_;
    if (msg.type == MsgType::kSetpoint) {
      if (!have_setpoint || newer(msg.sequence, newest.sequence)) {
        newest = msg;
        have_setpoint = true;
      }
    } else if (msg.type == MsgType::kCommand) {
      handle_command(msg, now, sink);
    }
  });
  if (have_setpoint) handle_setpoint(newest, now);
}

void Device::reply(const Message& msg, MsgType type, const uint8_t* tail, size_t n, FrameSink& sink) {
  uint8_t payload[kNakPayload];
  put_u16(payload, msg.sequence);
  std::memcpy(payload + 2, tail, n);
  last_reply_length_ = encode_frame(type, msg.sequence, payload, 2 + n, last_reply_);
  last_command_sequence_ = msg.sequence;
  have_last_command_ = true;
  sink.send(last_reply_, last_reply_length_);
}

void Device::handle_command(const Message& msg, double /*now*/, FrameSink& sink) {
  if (have_last_command_ && last_command_sequence_ == msg.sequence) {
    sink.send(last_reply_, last_reply_length_);  // a retry of a command already executed: answer again
    return;
  }
  const uint8_t id = msg.payload[0];
  if (id < 1 || id > 6) {
    const uint8_t tail[2] = {id, static_cast<uint8_t>(NakReason::kUnknownCommand)};
    reply(msg, MsgType::kNak, tail, 2, sink);
    return;
  }
  switch (static_cast<Command>(id)) {
    case Command::kEnable:
      if (faults_ & (fault::kWatchdog | fault::kEstop)) {
        const uint8_t tail[2] = {id, static_cast<uint8_t>(NakReason::kFaultLatched)};
        reply(msg, MsgType::kNak, tail, 2, sink);
        return;
      }
      if (!homed_) {
        const uint8_t tail[2] = {id, static_cast<uint8_t>(NakReason::kNotHomed)};
        reply(msg, MsgType::kNak, tail, 2, sink);
        return;
      }
      enabled_ = true;
      break;
    case Command::kDisable:
      enabled_ = false;
      stop_sliders();
      break;
    case Command::kHome:
      if (enabled_) {
        const uint8_t tail[2] = {id, static_cast<uint8_t>(NakReason::kBusy)};
        reply(msg, MsgType::kNak, tail, 2, sink);
        return;
      }
      if (faults_ & (fault::kWatchdog | fault::kEstop)) {
        const uint8_t tail[2] = {id, static_cast<uint8_t>(NakReason::kFaultLatched)};
        reply(msg, MsgType::kNak, tail, 2, sink);
        return;
      }
      start_homing();
      break;
    case Command::kZero:
      if (enabled_ || homing_) {
        const uint8_t tail[2] = {id, static_cast<uint8_t>(NakReason::kBusy)};
        reply(msg, MsgType::kNak, tail, 2, sink);
        return;
      }
      for (int i = 0; i < kNumSliders; ++i) set_zero(i, 0.0);
      stop_sliders();
      homed_ = true;
      break;
    case Command::kEstop:
      emergency_stop();
      break;
    case Command::kClearFault:
      faults_ = 0;
      break;
  }
  reply(msg, MsgType::kAck, &id, 1, sink);
}

void Device::handle_setpoint(const Message& msg, double now) {
  if (!(enabled_ && homed_)) return;  // ignored while stopped; the fault bits stay as they are
  double sp[kNumSliders];
  for (int i = 0; i < kNumSliders; ++i) sp[i] = get_f32(msg.payload + 4 * i);
  const bool valve = msg.payload[kNumSliders * 4] != 0;
  for (int i = 0; i < kNumSliders; ++i) {
    if (!(std::fabs(sp[i]) <= config_.travel + 1e-9)) {  // also refuses NaN
      faults_ |= fault::kOutOfTravel;
      return;
    }
  }
  for (int i = 0; i < kNumSliders; ++i) {
    if (std::fabs(sp[i] - positions_[i]) > config_.max_jump + 1e-9) {
      faults_ |= fault::kTooFast;
      return;
    }
  }
  faults_ &= static_cast<uint16_t>(~(fault::kOutOfTravel | fault::kTooFast));  // clear at an accepted one
  for (int i = 0; i < kNumSliders; ++i) targets_[i] = sp[i];
  applied_sequence_ = msg.sequence;
  if (valve != valve_command_) {
    valve_command_ = valve;
    valve_switching_ = true;
    valve_switch_at_ = now + config_.valve_delay;
  }
}

void Device::emergency_stop() {
  faults_ |= fault::kEstop;
  enabled_ = false;
  stop_sliders();
}

void Device::stop_sliders() {  // also ends a homing: the tables stay not homed
  homing_ = false;
  for (int i = 0; i < kNumSliders; ++i) {
    targets_[i] = positions_[i];
    velocities_[i] = 0.0;
    speed_limit_[i] = config_.max_velocity;
    phase_[i] = HomePhase::kIdle;
  }
}

void Device::move_to(int i, double target, double speed) {
  targets_[i] = target;
  speed_limit_[i] = speed;
  settled_[i] = false;
}

void Device::set_zero(int i, double position_now) {  // the slider is at position_now in the new frame
  const double shift = position_now - positions_[i];
  positions_[i] += shift;
  targets_[i] += shift;
  origin_[i] -= shift;
}

void Device::start_homing() {
  stop_sliders();
  homed_ = false;
  homing_ = true;
  home_failed_ = 0;
  faults_ &= static_cast<uint16_t>(~fault::kHomeFailed);
  const DeviceConfig& c = config_;
  for (int i = 0; i < kNumSliders; ++i) {
    const double x = positions_[i];
    if (end_stops_ >> i & 1) {  // on its switch: leave it first (a switch stuck closed never opens)
      phase_[i] = HomePhase::kLeave;
      move_to(i, x + c.home_offset + c.home_margin, c.home_fast_speed);
    } else {
      phase_[i] = HomePhase::kSeekFast;
      move_to(i, x - (c.travel + c.home_offset + c.home_margin), c.home_fast_speed);
    }
  }
}

void Device::fail_homing(int i) {
  home_failed_ = static_cast<uint16_t>(home_failed_ | 1u << i);
  faults_ |= fault::kHomeFailed;
  stop_sliders();
}

// One step of each table's homing: a phase ends when its switch changes or the table arrives at the
// phase's target (for a seek, the end of the distance it may cover: a failure).
void Device::home_step() {
  const DeviceConfig& c = config_;
  bool all_done = true;
  for (int i = 0; i < kNumSliders && homing_; ++i) {
    const bool closed = end_stops_ >> i & 1;
    const double x = positions_[i];
    const bool arrived = settled_[i];
    switch (phase_[i]) {
      case HomePhase::kLeave:  // ends where the switch opens; a seek where it closes
      case HomePhase::kSeekFast:
        if (closed == (phase_[i] == HomePhase::kSeekFast)) {
          phase_[i] = HomePhase::kBackOff;
          move_to(i, x + c.home_release, c.home_fast_speed);
        } else if (arrived) {
          fail_homing(i);
        }
        break;
      case HomePhase::kBackOff:
        if (arrived) {
          if (closed) {
            fail_homing(i);  // still closed after backing off: stuck
          } else {
            phase_[i] = HomePhase::kSeekSlow;
            move_to(i, x - (c.home_release + c.home_margin), c.home_slow_speed);
          }
        }
        break;
      case HomePhase::kSeekSlow:
        if (closed) {
          set_zero(i, -c.home_offset);
          phase_[i] = HomePhase::kReturn;
          move_to(i, 0.0, c.max_velocity);
        } else if (arrived) {
          fail_homing(i);
        }
        break;
      case HomePhase::kReturn:
        if (arrived) phase_[i] = HomePhase::kDone;
        break;
      case HomePhase::kIdle:
      case HomePhase::kDone:
        break;
    }
    all_done = all_done && phase_[i] == HomePhase::kDone;
  }
  if (homing_ && all_done) {
    homing_ = false;
    homed_ = true;
    for (int i = 0; i < kNumSliders; ++i) phase_[i] = HomePhase::kIdle;
  }
}

void Device::step(double now, double dt, FrameSink& sink) {
  if (enabled_ && have_valid_ && now - last_valid_ > config_.watchdog) {
    faults_ |= fault::kWatchdog;
    enabled_ = false;
    stop_sliders();
  }
  if (valve_switching_ && now >= valve_switch_at_) {
    valve_open_ = valve_command_;
    valve_switching_ = false;
  }
  if (homing_) home_step();
  const double amax = config_.max_acceleration;
  for (int i = 0; i < kNumSliders; ++i) {
    const double vmax = speed_limit_[i];
    const double error = targets_[i] - positions_[i];
    settled_[i] = error == 0.0 && velocities_[i] == 0.0;  // at rest for a whole tick (a homing phase ends)
    // Trapezoidal: the speed that can still stop at the target in whole ticks of dt, slowing by
    // amax * dt a tick (so the last tick before arrival never brakes harder than the limit).
    const double brake = amax * dt;
    double v_goal = 0.5 * (std::sqrt(brake * brake + 8.0 * amax * std::fabs(error)) - brake) *
                    (error >= 0 ? 1.0 : -1.0);
    v_goal = std::fmax(-vmax, std::fmin(vmax, v_goal));
    const double dv = std::fmax(-amax * dt, std::fmin(amax * dt, v_goal - velocities_[i]));
    velocities_[i] += dv;
    const double move = velocities_[i] * dt;
    if (std::fabs(move) >= std::fabs(error)) {
      positions_[i] = targets_[i];
      velocities_[i] = 0.0;
    } else {
      positions_[i] += move;
    }
  }
  if (!homing_) {  // a switch closed while its table moves towards it: stop everything, latched
    for (int i = 0; i < kNumSliders; ++i) {
      if ((end_stops_ >> i & 1) && velocities_[i] < 0.0) {
        emergency_stop();
        break;
      }
    }
  }
  if (now < next_status_) return;
  // A fixed schedule: the next status one period after the due time, not after this late tick (so the
  // stream keeps its rate); after a long stall it starts again from now.
  next_status_ = (now - next_status_ > config_.status_period) ? now + config_.status_period
                                                              : next_status_ + config_.status_period;
  status_sequence_ = static_cast<uint16_t>(status_sequence_ + 1);
  uint8_t payload[kStatusPayload];
  for (int i = 0; i < kNumSliders; ++i) put_f32(payload + 4 * i, static_cast<float>(positions_[i]));
  uint8_t* p = payload + 4 * kNumSliders;
  put_u16(p, faults_);
  p[2] = static_cast<uint8_t>((enabled_ ? 1 : 0) | (homed_ ? 2 : 0) | (valve_open_ ? 4 : 0) |
                              (homing_ ? 8 : 0));
  put_u16(p + 3, applied_sequence_);
  put_u32(p + 5, received_);
  put_u32(p + 9, reader_.bad_frames);
  put_u16(p + 13, end_stops_);
  put_u16(p + 15, home_failed_);
  uint8_t frame[kMaxFrame];
  const size_t n = encode_frame(MsgType::kStatus, status_sequence_, payload, sizeof payload, frame);
  sink.send(frame, n);
}

}  // namespace ckm
