// The firmware core built for the PC, behind a pseudo-terminal exactly like the Python emulator:
//   ckm-teensy-pc --link PATH [--duration S] [--drop P] [--corrupt P] [--delay S] [--unplug-at S]
//                 [--stall-at S --stall-for S] [--parent-pid PID] [--seed N]
//                 [--tables-at M,M,...] [--dead-switch K]
// prints PATH (a symlink that follows the live pty across an emulated unplug) as its first line.
// Faults are injected here, around the core, never inside it: dropped incoming frames, corrupted or
// delayed outgoing ones, a stalled device (stops reading), an unplug (the pty closes, a new one appears).
// The tables are simulated here too: each stands at --tables-at [m from home] when the device powers up
// (default: at home) and its end-stop switch closes at or below -home_offset; --dead-switch K (1-9) never
// closes.
#include <fcntl.h>
#include <pty.h>
#include <signal.h>
#include <sys/select.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <string>

#include "../core/device.hpp"

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

double now_s() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

struct Options {
  std::string link;
  double duration = -1, drop = 0, corrupt = 0, delay = 0, unplug_at = -1, stall_at = -1, stall_for = 0;
  long parent_pid = 0;
  unsigned seed = 0;
  double tables_at[ckm::kNumSliders] = {};
  int dead_switch = 0;
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "ckm-teensy-pc: error: %s\n", why);
  std::exit(2);
}

double number(const char* text, const char* name, double lo, double hi) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !(v >= lo && v <= hi)) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "%s %s; allowed: %g to %g", name, text, lo, hi);
    usage(msg);
  }
  return v;
}

// The tables' positions at power-up: 9 comma-separated metres, each within the switch and the far end.
void parse_tables(const char* text, double* out) {
  const ckm::DeviceConfig c;
  std::string rest = text;
  for (int i = 0; i < ckm::kNumSliders; ++i) {
    const size_t comma = rest.find(',');
    if ((comma == std::string::npos) != (i == ckm::kNumSliders - 1)) {
      usage("--tables-at: 9 comma-separated metres");
    }
    const std::string item = rest.substr(0, comma);
    out[i] = number(item.c_str(), "--tables-at", -(c.home_offset + c.home_release), c.travel);
    rest = comma == std::string::npos ? "" : rest.substr(comma + 1);
  }
}

uint16_t switches(const ckm::Device& d, const Options& o) {
  uint16_t closed = 0;
  for (int i = 0; i < ckm::kNumSliders; ++i) {
    const double at = o.tables_at[i] + d.positions()[i] + d.origin()[i];
    if (i + 1 != o.dead_switch && at <= -d.config().home_offset) {
      closed = static_cast<uint16_t>(closed | 1u << i);
    }
  }
  return closed;
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage(("a value after " + a).c_str());
    const char* v = argv[++i];
    if (a == "--link") o.link = v;
    else if (a == "--duration") o.duration = number(v, "--duration", 1e-3, 1e9);
    else if (a == "--drop") o.drop = number(v, "--drop", 0, 1);
    else if (a == "--corrupt") o.corrupt = number(v, "--corrupt", 0, 1);
    else if (a == "--delay") o.delay = number(v, "--delay", 0, 10);
    else if (a == "--unplug-at") o.unplug_at = number(v, "--unplug-at", 1e-3, 1e9);
    else if (a == "--stall-at") o.stall_at = number(v, "--stall-at", 0, 1e9);
    else if (a == "--stall-for") o.stall_for = number(v, "--stall-for", 0, 1e9);
    else if (a == "--parent-pid") o.parent_pid = static_cast<long>(number(v, "--parent-pid", 1, 4194304));
    else if (a == "--seed") o.seed = static_cast<unsigned>(number(v, "--seed", 0, 4294967295.0));
    else if (a == "--tables-at") parse_tables(v, o.tables_at);
    else if (a == "--dead-switch") o.dead_switch = static_cast<int>(number(v, "--dead-switch", 0, ckm::kNumSliders));
    else usage(("unknown option " + a).c_str());
  }
  if (o.link.empty()) usage("--link PATH is required");
  return o;
}

// Outgoing frames wait here for their release time (the --delay fault); a fixed ring, no heap.
struct Pending {
  double at;
  size_t n;
  uint8_t frame[ckm::kMaxFrame];
};

class Pty final : public ckm::FrameSink {
 public:
  Pty(const Options& o, std::mt19937& rng) : o_(o), rng_(rng) {}

  bool plug() {
    int slave = -1;
    if (openpty(&master_, &slave, nullptr, nullptr, nullptr) != 0) return false;
    termios t;
    tcgetattr(slave, &t);
    cfmakeraw(&t);
    tcsetattr(slave, TCSANOW, &t);
    fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK);  // never block on a PC that stops reading
    slave_ = slave;
    const std::string tmp = o_.link + ".new";
    unlink(tmp.c_str());
    if (symlink(ttyname(slave), tmp.c_str()) != 0 || rename(tmp.c_str(), o_.link.c_str()) != 0) return false;
    return true;
  }

  void unplug() {
    if (master_ >= 0) close(master_);
    if (slave_ >= 0) close(slave_);
    master_ = slave_ = -1;
  }

  int fd() const { return master_; }

  void send(const uint8_t* frame, size_t n) override {
    if (count_ == kQueue || n > ckm::kMaxFrame) return;  // a full queue drops, as a Teensy's USB does
    Pending& p = queue_[(head_ + count_++) % kQueue];
    std::memcpy(p.frame, frame, n);
    p.n = n;
    p.at = now_s() + o_.delay;
    if (n > 1 && unit_(rng_) < o_.corrupt) {
      const size_t k = std::uniform_int_distribution<size_t>(0, n - 2)(rng_);
      p.frame[k] = static_cast<uint8_t>(p.frame[k] ^ 0x5A) ? static_cast<uint8_t>(p.frame[k] ^ 0x5A) : 1;
    }
  }

  void flush(double now) {
    while (count_ > 0 && queue_[head_].at <= now) {
      const Pending& p = queue_[head_];
      if (master_ >= 0) {
        ssize_t ignored = write(master_, p.frame, p.n);
        (void)ignored;
      }
      head_ = (head_ + 1) % kQueue;
      --count_;
    }
  }

  // Incoming bytes, with whole frames dropped at random (the --drop fault), into the device.
  void feed(ckm::Device& device, const uint8_t* data, size_t n, double now) {
    for (size_t i = 0; i < n; ++i) {
      if (length_ < sizeof frame_) frame_[length_++] = data[i];
      if (data[i] == 0) {
        if (!(o_.drop > 0 && unit_(rng_) < o_.drop)) device.receive(frame_, length_, now, *this);
        length_ = 0;
      }
    }
  }

 private:
  static constexpr size_t kQueue = 64;
  const Options& o_;
  std::mt19937& rng_;
  std::uniform_real_distribution<double> unit_{0.0, 1.0};
  int master_ = -1, slave_ = -1;
  Pending queue_[kQueue];
  size_t head_ = 0, count_ = 0;
  uint8_t frame_[ckm::kMaxFrame + 1];
  size_t length_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  signal(SIGHUP, on_signal);
  signal(SIGPIPE, SIG_IGN);
  std::mt19937 rng(o.seed);
  ckm::Device device;
  Pty pty(o, rng);
  if (!pty.plug()) {
    std::fprintf(stderr, "ckm-teensy-pc: error: --link %s: cannot make the pty link (%s)\n", o.link.c_str(),
                 std::strerror(errno));
    return 2;
  }
  std::printf("%s\n", o.link.c_str());
  std::fflush(stdout);
  const double tick = 0.002, start = now_s();
  double last = start, unplugged_since = -1, parent_checked = start;
  bool unplugged_once = false;
  uint8_t buffer[4096];
  while (!g_stop && (o.duration < 0 || now_s() - start < o.duration)) {
    double now = now_s();
    const double elapsed = now - start;
    if (o.unplug_at >= 0 && !unplugged_once && elapsed >= o.unplug_at && pty.fd() >= 0) {
      pty.unplug();
      unplugged_once = true;
      unplugged_since = now;
    }
    if (unplugged_since >= 0 && pty.fd() < 0 && now - unplugged_since >= 0.5) {
      if (!pty.plug()) break;
      unplugged_since = -1;
    }
    const bool stalled = o.stall_at >= 0 && o.stall_at <= elapsed && elapsed < o.stall_at + o.stall_for;
    if (pty.fd() >= 0 && !stalled) {
      fd_set read_set;
      FD_ZERO(&read_set);
      FD_SET(pty.fd(), &read_set);
      timeval tv{0, static_cast<suseconds_t>(tick * 1e6)};
      if (select(pty.fd() + 1, &read_set, nullptr, nullptr, &tv) > 0) {
        const ssize_t n = read(pty.fd(), buffer, sizeof buffer);
        if (n > 0) pty.feed(device, buffer, static_cast<size_t>(n), now_s());
      }
    } else {
      usleep(static_cast<useconds_t>(tick * 1e6));
    }
    now = now_s();
    device.set_end_stops(switches(device, o));
    device.step(now, now - last, pty);
    last = now;
    pty.flush(now);
    if (o.parent_pid > 0 && now - parent_checked > 0.5) {
      parent_checked = now;
      if (kill(static_cast<pid_t>(o.parent_pid), 0) != 0 && errno == ESRCH) break;  // our spawner is gone
    }
  }
  pty.unplug();
  return 0;
}
