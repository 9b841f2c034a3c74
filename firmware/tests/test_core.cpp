// Tests of the firmware core on the PC: the protocol's standard vectors and the device's behaviour in
// simulated time. Prints "N passed, N failed" and exits non-zero on a failure.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "../core/device.hpp"

namespace {

int passed = 0, failed = 0;

void check(bool ok, const char* what, int line) {
  if (ok) {
    ++passed;
  } else {
    ++failed;
    std::printf("FAILED line %d: %s\n", line, what);
  }
}
#define CHECK(x) check((x), #x, __LINE__)

using Bytes = std::vector<uint8_t>;

Bytes run(uint8_t from, int count) {  // from, from + 1, ... (count bytes, wrapping)
  Bytes b;
  for (int k = 0; k < count; ++k) b.push_back(static_cast<uint8_t>(from + k));
  return b;
}

void test_crc_and_cobs_vectors() {
  const char* s = "123456789";
  CHECK(ckm::crc16(reinterpret_cast<const uint8_t*>(s), 9) == 0x29B1);
  struct Vector {
    Bytes in, out;
  };
  Bytes r1 = run(1, 254), r0 = run(0, 255), r255 = run(1, 255);
  Bytes e1 = {0xFF};
  e1.insert(e1.end(), r1.begin(), r1.end());
  Bytes e0 = {0x01, 0xFF};
  e0.insert(e0.end(), r1.begin(), r1.end());
  Bytes e255 = e1;
  e255.push_back(0x02);
  e255.push_back(0xFF);
  Bytes r2 = run(2, 254);
  r2.push_back(0x00);
  Bytes e2 = {0xFF};
  e2.insert(e2.end(), r2.begin(), r2.end() - 1);
  e2.push_back(0x01);
  e2.push_back(0x01);
  const Vector vectors[] = {
      {{0x00}, {0x01, 0x01}},
      {{0x00, 0x00}, {0x01, 0x01, 0x01}},
      {{0x00, 0x11, 0x00}, {0x01, 0x02, 0x11, 0x01}},
      {{0x11, 0x22, 0x00, 0x33}, {0x03, 0x11, 0x22, 0x02, 0x33}},
      {{0x11, 0x22, 0x33, 0x44}, {0x05, 0x11, 0x22, 0x33, 0x44}},
      {{0x11, 0x00, 0x00, 0x00}, {0x02, 0x11, 0x01, 0x01, 0x01}},
      {r1, e1},
      {r0, e0},
      {r255, e255},
      {r2, e2},
  };
  for (const Vector& v : vectors) {
    uint8_t enc[600], dec[600];
    const size_t n = ckm::cobs_encode(v.in.data(), v.in.size(), enc);
    CHECK(Bytes(enc, enc + n) == v.out);
    const int m = ckm::cobs_decode(v.out.data(), v.out.size(), dec, sizeof dec);
    CHECK(m == static_cast<int>(v.in.size()) && Bytes(dec, dec + m) == v.in);
  }
  const uint8_t bad[] = {0x05, 0x11, 0x00};
  uint8_t dec[16];
  CHECK(ckm::cobs_decode(bad, sizeof bad, dec, sizeof dec) == -1);  // a zero inside, a block past the end
}

void test_frames() {
  uint8_t payload[ckm::kCommandPayload] = {static_cast<uint8_t>(ckm::Command::kHome)};
  uint8_t frame[ckm::kMaxFrame];
  const size_t n = ckm::encode_frame(ckm::MsgType::kCommand, 0x1234, payload, 1, frame);
  CHECK(frame[n - 1] == 0 && std::memchr(frame, 0, n - 1) == nullptr);
  uint8_t body[16];
  ckm::cobs_decode(frame, n - 1, body, sizeof body);
  CHECK(body[0] == 2 && body[1] == 3 && body[2] == 0x34 && body[3] == 0x12);  // little-endian sequence
  ckm::Message msg;
  CHECK(ckm::decode_frame(frame, n - 1, &msg) && msg.sequence == 0x1234 && msg.payload[0] == 3);
  frame[2] ^= 0x01;
  CHECK(!ckm::decode_frame(frame, n - 1, &msg));  // the CRC catches a flipped bit
  CHECK(ckm::newer(0x0000, 0xFFFF) && !ckm::newer(0xFFFF, 0x0000) && !ckm::newer(7, 7));
}

struct Capture final : ckm::FrameSink {
  std::vector<ckm::Message> messages;
  void send(const uint8_t* frame, size_t n) override {
    ckm::Message m;
    if (ckm::decode_frame(frame, n - 1, &m)) messages.push_back(m);
  }
  int count(ckm::MsgType t) const {
    int k = 0;
    for (const auto& m : messages) k += m.type == t;
    return k;
  }
};

uint16_t g_sequence = 0;

void command(ckm::Device& d, ckm::Command c, double now, Capture& out, uint16_t seq = 0) {
  uint8_t p[1] = {static_cast<uint8_t>(c)}, frame[ckm::kMaxFrame];
  const size_t n = ckm::encode_frame(ckm::MsgType::kCommand, seq ? seq : ++g_sequence, p, 1, frame);
  d.receive(frame, n, now, out);
}

void setpoint(ckm::Device& d, const double* sp, bool valve, double now, Capture& out) {
  uint8_t p[ckm::kSetpointPayload], frame[ckm::kMaxFrame];
  for (int i = 0; i < ckm::kNumSliders; ++i) ckm::put_f32(p + 4 * i, static_cast<float>(sp[i]));
  p[ckm::kNumSliders * 4] = valve ? 1 : 0;
  const size_t n = ckm::encode_frame(ckm::MsgType::kSetpoint, ++g_sequence, p, sizeof p, frame);
  d.receive(frame, n, now, out);
}

void test_commands() {
  ckm::Device d;
  Capture out;
  command(d, ckm::Command::kEnable, 0.0, out);
  CHECK(out.messages.back().type == ckm::MsgType::kNak && out.messages.back().payload[3] == 3);  // not homed
  command(d, ckm::Command::kZero, 0.0, out);  // the tables stand at home (parked): zero them there
  command(d, ckm::Command::kEnable, 0.0, out);
  CHECK(out.messages.back().type == ckm::MsgType::kAck && d.enabled());
  command(d, ckm::Command::kZero, 0.0, out);
  CHECK(out.messages.back().type == ckm::MsgType::kNak && out.messages.back().payload[3] == 4);  // busy
  command(d, ckm::Command::kHome, 0.0, out);
  CHECK(out.messages.back().type == ckm::MsgType::kNak && out.messages.back().payload[3] == 4);
  command(d, ckm::Command::kEstop, 0.0, out, 500);
  CHECK(!d.enabled() && (d.faults() & ckm::fault::kEstop));
  const size_t before = out.messages.size();
  command(d, ckm::Command::kEstop, 0.0, out, 500);  // a retry with the same sequence: answered again
  CHECK(out.messages.size() == before + 1 && out.messages.back().sequence == 500);
  command(d, ckm::Command::kEnable, 0.0, out);
  CHECK(out.messages.back().type == ckm::MsgType::kNak && out.messages.back().payload[3] == 2);  // latched
  command(d, ckm::Command::kClearFault, 0.0, out);
  command(d, ckm::Command::kEnable, 0.0, out);
  CHECK(d.enabled() && d.faults() == 0);
  d.emergency_stop();  // a device-side safety input
  CHECK(!d.enabled() && (d.faults() & ckm::fault::kEstop));
  command(d, ckm::Command::kHome, 0.0, out);
  CHECK(out.messages.back().type == ckm::MsgType::kNak && out.messages.back().payload[3] == 2);  // latched
  command(d, ckm::Command::kClearFault, 0.0, out);
  command(d, ckm::Command::kEnable, 0.0, out);
  uint8_t p[1] = {42}, frame[ckm::kMaxFrame];
  const size_t n = ckm::encode_frame(ckm::MsgType::kCommand, ++g_sequence, p, 1, frame);
  d.receive(frame, n, 0.0, out);
  CHECK(out.messages.back().type == ckm::MsgType::kNak && out.messages.back().payload[3] == 1);
}

void ready(ckm::Device& d, Capture& out) {
  command(d, ckm::Command::kClearFault, 0.0, out);
  command(d, ckm::Command::kZero, 0.0, out);
  command(d, ckm::Command::kEnable, 0.0, out);
}

void test_setpoint_checks() {
  ckm::Device d;
  Capture out;
  double sp[ckm::kNumSliders] = {};
  setpoint(d, sp, false, 0.0, out);
  CHECK(d.applied_sequence() == 0);  // ignored while disabled
  ready(d, out);
  sp[2] = 0.05;  // past the 30 mm travel
  setpoint(d, sp, false, 0.0, out);
  CHECK((d.faults() & ckm::fault::kOutOfTravel) && d.targets()[2] == 0.0);
  sp[2] = 0.025;  // a 25 mm jump from where the slider is
  setpoint(d, sp, false, 0.0, out);
  CHECK((d.faults() & ckm::fault::kTooFast) && (d.faults() & ckm::fault::kOutOfTravel));  // kept until accepted
  sp[2] = NAN;
  setpoint(d, sp, false, 0.0, out);
  CHECK(d.targets()[2] == 0.0);  // NaN is refused
  sp[2] = 0.01;
  setpoint(d, sp, true, 0.0, out);
  CHECK(d.faults() == 0 && std::fabs(d.targets()[2] - 0.01) < 1e-7);  // both bits clear at an accepted one
}

size_t append_setpoint(uint8_t* buffer, double value, uint16_t seq) {
  uint8_t p[ckm::kSetpointPayload] = {};
  for (int i = 0; i < ckm::kNumSliders; ++i) ckm::put_f32(p + 4 * i, static_cast<float>(value));
  return ckm::encode_frame(ckm::MsgType::kSetpoint, seq, p, sizeof p, buffer);
}

void test_a_burst_applies_only_its_newest_setpoint() {
  // Frames that piled up while the loop was late arrive in one read: only the newest set-point (by
  // sequence, wherever it sits in the burst) is applied; a command in the burst is still answered.
  ckm::Device d;
  Capture out;
  ready(d, out);
  uint8_t burst[8 * ckm::kMaxFrame];
  size_t n = 0;
  const uint16_t first = static_cast<uint16_t>(g_sequence + 1);
  n += append_setpoint(burst + n, 0.001, first);
  n += append_setpoint(burst + n, 0.004, static_cast<uint16_t>(first + 3));  // the newest, not last
  n += append_setpoint(burst + n, 0.002, static_cast<uint16_t>(first + 1));
  uint8_t c[1] = {static_cast<uint8_t>(ckm::Command::kClearFault)};
  n += ckm::encode_frame(ckm::MsgType::kCommand, static_cast<uint16_t>(first + 4), c, 1, burst + n);
  n += append_setpoint(burst + n, 0.003, static_cast<uint16_t>(first + 2));
  g_sequence = static_cast<uint16_t>(first + 4);
  out.messages.clear();
  const uint32_t received = d.received();
  d.receive(burst, n, 0.0, out);
  CHECK(d.received() == received + 5);
  CHECK(d.applied_sequence() == first + 3);
  for (int i = 0; i < ckm::kNumSliders; ++i) CHECK(std::fabs(d.targets()[i] - 0.004) < 1e-7);
  CHECK(out.count(ckm::MsgType::kAck) == 1);
  // The same frames one per read: each is applied as it comes (an older one after a newer is not).
  ckm::Device e;
  Capture out2;
  ready(e, out2);
  uint8_t frame[ckm::kMaxFrame];
  const uint16_t s = static_cast<uint16_t>(g_sequence + 1);
  e.receive(frame, append_setpoint(frame, 0.001, s), 0.0, out2);
  CHECK(e.applied_sequence() == s);
  e.receive(frame, append_setpoint(frame, 0.002, static_cast<uint16_t>(s + 1)), 0.0, out2);
  CHECK(e.applied_sequence() == s + 1 && std::fabs(e.targets()[0] - 0.002) < 1e-7);
  g_sequence = static_cast<uint16_t>(s + 1);
}

void test_motion_watchdog_valve_and_status_rate() {
  ckm::Device d;
  Capture out;
  ready(d, out);
  double sp[ckm::kNumSliders];
  for (int i = 0; i < ckm::kNumSliders; ++i) sp[i] = 0.0198 * (i - 4) / 4.0;
  setpoint(d, sp, true, 0.0, out);
  const double dt = 0.001;
  double prev[ckm::kNumSliders] = {}, v_max = 0.0, arrival = -1.0;
  out.messages.clear();
  for (int k = 1; k <= 1000; ++k) {
    const double now = k * dt;
    if (k % 10 == 0) setpoint(d, sp, true, now, out);  // streamed at 100 Hz, as the PC does
    d.step(now, dt, out);
    bool all = true;
    for (int i = 0; i < ckm::kNumSliders; ++i) {
      v_max = std::fmax(v_max, std::fabs(d.positions()[i] - prev[i]) / dt);
      prev[i] = d.positions()[i];
      all = all && d.positions()[i] == static_cast<double>(static_cast<float>(sp[i]));
    }
    if (all && arrival < 0) arrival = now;
    if (k == 40) CHECK(!d.valve_open());  // the valve switches after its 50 ms delay
    if (k == 60) CHECK(d.valve_open());
  }
  CHECK(v_max <= 0.08 * (1 + 1e-9));
  const double t_min = 0.0198 / 0.08 + 0.08 / 2.0;  // the trapezoid's time for the longest move
  CHECK(arrival > t_min - 0.01 && arrival < t_min + 0.05);
  const int statuses = out.count(ckm::MsgType::kStatus);
  CHECK(statuses >= 99 && statuses <= 101);  // 100 Hz on a fixed schedule
  CHECK(d.enabled());
  d.step(1.3, 0.3, out);  // the PC fell silent at 1.0 s: 300 ms later the watchdog (250 ms) has stopped it
  CHECK(!d.enabled() && (d.faults() & ckm::fault::kWatchdog));
  command(d, ckm::Command::kEnable, 1.6, out);
  CHECK(!d.enabled());  // latched until CLEAR_FAULT
}

void test_late_ticks_keep_the_status_rate() {
  ckm::Device d;
  Capture out;
  double now = 0.0;
  for (int k = 0; k < 300; ++k) {  // a loop that ticks every 3 ms: 100 status frames a second still
    now += 0.003;
    d.step(now, 0.003, out);
  }
  const int statuses = out.count(ckm::MsgType::kStatus);
  CHECK(statuses >= 89 && statuses <= 91);  // 0.9 s
}

// The tables on their lead screws with an end-stop switch at each home end: each stands at start[i]
// [m, from home] when the device powers up; a switch closes at or below -home_offset (a dead one never, a
// stuck one always).
struct Tables {
  double start[ckm::kNumSliders] = {};
  int dead = -1, stuck = -1;
  double at(const ckm::Device& d, int i) const { return start[i] + d.positions()[i] + d.origin()[i]; }
  uint16_t switches(const ckm::Device& d) const {
    uint16_t closed = 0;
    for (int i = 0; i < ckm::kNumSliders; ++i) {
      const bool on = i == stuck || (i != dead && at(d, i) <= -d.config().home_offset);
      if (on) closed = static_cast<uint16_t>(closed | 1u << i);
    }
    return closed;
  }
};

struct HomingRun {
  double seconds = 0, max_speed = 0, max_acceleration = 0;
  double min_at[ckm::kNumSliders], max_at[ckm::kNumSliders];
  bool saw_homing_flag = false, acked = false;
  uint16_t end_stops_seen = 0;
};

// HOME, then 1 kHz ticks (the Teensy layer's) with the switches read before each, until the homing ends.
HomingRun home(ckm::Device& d, const Tables& t, Capture& out, double limit = 20.0) {
  HomingRun r;
  const double dt = 0.001;
  double prev_at[ckm::kNumSliders], prev_v[ckm::kNumSliders] = {};
  for (int i = 0; i < ckm::kNumSliders; ++i) r.min_at[i] = r.max_at[i] = prev_at[i] = t.at(d, i);
  d.set_end_stops(t.switches(d));
  command(d, ckm::Command::kHome, 0.0, out);
  r.acked = out.messages.back().type == ckm::MsgType::kAck;
  int k = 0;
  for (; d.homing() && k * dt < limit; ++k) {
    const double now = (k + 1) * dt;
    d.set_end_stops(t.switches(d));
    d.step(now, dt, out);
    for (int i = 0; i < ckm::kNumSliders; ++i) {
      const double x = t.at(d, i), v = (x - prev_at[i]) / dt;
      r.max_speed = std::fmax(r.max_speed, std::fabs(v));
      if (k > 0) r.max_acceleration = std::fmax(r.max_acceleration, std::fabs(v - prev_v[i]) / dt);
      r.min_at[i] = std::fmin(r.min_at[i], x);
      r.max_at[i] = std::fmax(r.max_at[i], x);
      prev_at[i] = x;
      prev_v[i] = v;
    }
    for (const auto& m : out.messages) {
      if (m.type != ckm::MsgType::kStatus) continue;
      r.saw_homing_flag = r.saw_homing_flag || (m.payload[4 * ckm::kNumSliders + 2] & 8);
      r.end_stops_seen = static_cast<uint16_t>(r.end_stops_seen | ckm::get_u16(m.payload + 4 * ckm::kNumSliders + 13));
    }
    out.messages.clear();
  }
  r.seconds = k * dt;
  return r;
}

void test_homing_finds_every_switch() {
  // From anywhere in the travel, on its switch too, every table ends at its home, within the limits.
  ckm::Device d;
  Capture out;
  Tables t;
  const double starts[ckm::kNumSliders] = {0.0, 0.030, -0.030, 0.012, -0.0325, 0.0, -0.005, 0.021, -0.018};
  for (int i = 0; i < ckm::kNumSliders; ++i) t.start[i] = starts[i];
  const HomingRun r = home(d, t, out);
  CHECK(r.acked);
  CHECK(d.homed() && !d.homing() && d.faults() == 0 && d.home_failed() == 0);
  CHECK(r.saw_homing_flag && (r.end_stops_seen & 1u << 4));  // STATUS says so while it homes
  for (int i = 0; i < ckm::kNumSliders; ++i) {
    CHECK(d.positions()[i] == 0.0);
    CHECK(std::fabs(t.at(d, i)) <= d.config().home_slow_speed * 0.001 + 1e-9);  // one tick's slow approach
    CHECK(r.min_at[i] > -d.config().home_offset - 0.001);  // the fast seek's stop past the switch is short
  }
  CHECK(r.max_speed <= d.config().max_velocity * (1 + 1e-9));
  // Measured from the positions: the profile brakes by at most amax * dt a tick, but the last tick of a
  // move is cut short at the target (its measured speed is lower than the profile's).
  CHECK(r.max_acceleration <= d.config().max_acceleration * 1.1);
  const double far = 0.030 + d.config().home_offset;  // the far end: the longest seek, the longest return
  CHECK(r.seconds > far / d.config().home_fast_speed && r.seconds < 5.0);
  command(d, ckm::Command::kEnable, r.seconds, out);
  CHECK(out.messages.back().type == ckm::MsgType::kAck && d.enabled());
}

void test_a_dead_switch_is_a_latched_fault_within_the_travel() {
  ckm::Device d;
  Capture out;
  Tables t;
  t.start[3] = 0.030;  // the far end: the longest way to its switch
  t.dead = 3;
  const HomingRun r = home(d, t, out);
  CHECK(!d.homed() && !d.homing() && (d.faults() & ckm::fault::kHomeFailed) && d.home_failed() == 1u << 3);
  const ckm::DeviceConfig& c = d.config();
  CHECK(r.min_at[3] >= 0.030 - (c.travel + c.home_offset + c.home_margin) - 1e-9);  // travel + margin
  CHECK(r.max_speed <= c.max_velocity * (1 + 1e-9));
  double at[ckm::kNumSliders];
  for (int i = 0; i < ckm::kNumSliders; ++i) at[i] = t.at(d, i);
  for (int k = 1; k <= 500; ++k) {  // nothing moves after the fault
    d.set_end_stops(t.switches(d));
    d.step(r.seconds + k * 0.001, 0.001, out);
  }
  for (int i = 0; i < ckm::kNumSliders; ++i) CHECK(t.at(d, i) == at[i]);
  command(d, ckm::Command::kEnable, r.seconds + 1.0, out);
  CHECK(out.messages.back().type == ckm::MsgType::kNak && out.messages.back().payload[3] == 3);  // not homed
  uint16_t named = 0;
  for (const auto& m : out.messages) {
    if (m.type == ckm::MsgType::kStatus) named = ckm::get_u16(m.payload + 4 * ckm::kNumSliders + 15);
  }
  CHECK(named == 1u << 3);  // STATUS names the slider
  t.dead = -1;  // the wire mended: HOME again homes (it clears HOME_FAILED)
  home(d, t, out);
  CHECK(d.homed() && d.faults() == 0);
}

void test_a_stuck_switch_is_a_fault() {
  ckm::Device d;
  Capture out;
  Tables t;
  t.stuck = 7;
  const HomingRun r = home(d, t, out);
  CHECK(!d.homed() && (d.faults() & ckm::fault::kHomeFailed) && d.home_failed() == 1u << 7);
  CHECK(r.max_at[7] <= d.config().home_offset + d.config().home_margin + 1e-9);
}

void test_disable_ends_a_homing_and_end_stops_stop_motion() {
  ckm::Device d;
  Capture out;
  Tables t;
  d.set_end_stops(t.switches(d));
  command(d, ckm::Command::kHome, 0.0, out);
  for (int k = 1; k <= 100; ++k) d.step(k * 0.001, 0.001, out);
  CHECK(d.homing() && d.driving() && !d.enabled());
  command(d, ckm::Command::kDisable, 0.1, out);
  const double x = d.positions()[0];
  for (int k = 101; k <= 200; ++k) d.step(k * 0.001, 0.001, out);
  CHECK(!d.homing() && !d.homed() && !d.driving() && d.positions()[0] == x);
  // Homed and enabled: a switch that closes while its table moves towards it stops everything (latched).
  home(d, t, out);
  command(d, ckm::Command::kEnable, 0.0, out);
  double sp[ckm::kNumSliders] = {};
  sp[2] = -0.015;
  setpoint(d, sp, false, 0.0, out);
  for (int k = 1; k <= 50; ++k) d.step(k * 0.001, 0.001, out);
  CHECK(d.enabled());
  d.set_end_stops(1u << 2);  // the table is nearer its switch than the robot thinks
  d.step(0.051, 0.001, out);
  CHECK(!d.enabled() && (d.faults() & ckm::fault::kEstop));
}

}  // namespace

int main() {
  test_crc_and_cobs_vectors();
  test_frames();
  test_commands();
  test_setpoint_checks();
  test_a_burst_applies_only_its_newest_setpoint();
  test_motion_watchdog_valve_and_status_rate();
  test_late_ticks_keep_the_status_rate();
  test_homing_finds_every_switch();
  test_a_dead_switch_is_a_latched_fault_within_the_travel();
  test_a_stuck_switch_is_a_fault();
  test_disable_ends_a_homing_and_end_stops_stop_motion();
  std::printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
