// trident_fw_host: the firmware core on a PC, speaking the protocol over a pseudo-terminal
// (or any tty/FIFO path) against a simple motor + encoder plant, at 1 kHz real time.
//
//   trident_fw_host [--port PATH] [--link PATH] [--duration S] [--inertia J]
//                   [--reverse-encoder J] [--reverse-motor J] [--current-offset J=AMPS]
//                   [--battery-voltage V]
//
// Without --port it creates a pty and prints "PTY <slave path>" on stdout; --link also makes a
// symlink to it (e.g. /tmp/trident). Firmware LOG text is echoed to stderr. SIGINT/SIGTERM
// stop it. Fault injection for tests: SIGUSR1 toggles a cut host->firmware line (received
// bytes are discarded), to starve the heartbeat watchdog while the host keeps running; SIGUSR2
// toggles joint 2 forced against its -100 deg mechanical stop (as by a hand), and back to 0.
// The wiring faults (the emulator's flags of the same names) are set at start: a swapped
// encoder A/B or motor leads of joint J, a current sensor off by AMPS, the battery at V volts.
#include <fcntl.h>
#include <signal.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "../src/core/firmware.h"
#include "plant.h"

namespace {

volatile sig_atomic_t g_stop = 0;
volatile sig_atomic_t g_deaf = 0;
volatile sig_atomic_t g_forced = 0;
void on_signal(int) { g_stop = 1; }
void on_usr1(int) { g_deaf = !g_deaf; }
void on_usr2(int) { g_forced = !g_forced; }

struct Options {
  std::string port;
  std::string link;
  double duration = 0.0;  // [s], 0 = until signalled
  double inertia = 0.0;   // [kg*m^2], 0 = plant default
  trident::host::PlantParams plant;  // with the wiring faults of the flags
};

[[noreturn]] void usage(const char *argv0, const char *why) {
  std::fprintf(stderr, "%s: %s\nusage: %s [--port PATH] [--link PATH] [--duration S] "
               "[--inertia KG_M2] [--reverse-encoder J] [--reverse-motor J] "
               "[--current-offset J=AMPS] [--battery-voltage V]\n", argv0, why, argv0);
  std::exit(2);
}

Options parse(int argc, char **argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage(argv[0], ("missing value after " + a).c_str());
    const char *v = argv[++i];
    char *end = nullptr;
    if (a == "--port") {
      o.port = v;
    } else if (a == "--link") {
      o.link = v;
    } else if (a == "--duration") {
      o.duration = std::strtod(v, &end);
      if (*end != '\0' || o.duration < 0) usage(argv[0], "--duration needs seconds >= 0");
    } else if (a == "--inertia") {
      o.inertia = std::strtod(v, &end);
      if (*end != '\0' || !(o.inertia > 0)) usage(argv[0], "--inertia needs kg*m^2 > 0");
    } else if (a == "--reverse-encoder" || a == "--reverse-motor") {
      const int j = v[0] - '1';
      if ((j != 0 && j != 1) || v[1] != '\0') usage(argv[0], (a + " needs joint 1 or 2").c_str());
      (a == "--reverse-encoder" ? o.plant.encoder_sign : o.plant.motor_sign)[j] = -1;
    } else if (a == "--current-offset") {
      const int j = v[0] - '1';
      if ((j != 0 && j != 1) || v[1] != '=') usage(argv[0], "--current-offset needs J=AMPS");
      o.plant.current_offset[j] = std::strtod(v + 2, &end);
      if (*end != '\0') usage(argv[0], "--current-offset needs J=AMPS");
    } else if (a == "--battery-voltage") {
      o.plant.v_battery = std::strtod(v, &end);
      if (*end != '\0' || !(o.plant.v_battery >= 0)) {
        usage(argv[0], "--battery-voltage needs volts >= 0");
      }
    } else {
      usage(argv[0], ("unknown option " + a).c_str());
    }
  }
  return o;
}

void make_raw(int fd) {
  termios t{};
  if (tcgetattr(fd, &t) == 0) {
    cfmakeraw(&t);
    tcsetattr(fd, TCSANOW, &t);
  }
}

// Returns the fd to talk on; for a pty also keeps the slave open (`*slave_fd`) so the driver
// can close and reopen it without the master seeing a hang-up.
int open_link(const Options &o, int *slave_fd, std::string *path) {
  if (!o.port.empty()) {
    const int fd = open(o.port.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
      std::fprintf(stderr, "trident_fw_host: cannot open %s: %s\n", o.port.c_str(),
                   std::strerror(errno));
      std::exit(1);
    }
    if (isatty(fd)) make_raw(fd);
    *path = o.port;
    return fd;
  }
  const int master = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
  if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) {
    std::fprintf(stderr, "trident_fw_host: no pty: %s\n", std::strerror(errno));
    std::exit(1);
  }
  *path = ptsname(master);
  *slave_fd = open(path->c_str(), O_RDWR | O_NOCTTY);
  if (*slave_fd >= 0) make_raw(*slave_fd);  // no echo, no CR/LF mangling
  return master;
}

// Echo firmware LOG messages to stderr (what a human watching the host program wants).
class LogEcho {
 public:
  void feed(const uint8_t *data, size_t n) {
    trident::proto::Packet p;
    for (size_t i = 0; i < n; ++i) {
      if (d_.push(data[i], &p) != trident::proto::Deframer::Result::kPacket) continue;
      if (p.type != static_cast<uint8_t>(trident::proto::MsgType::kLog) || p.len < 1) continue;
      static const char *levels[] = {"DEBUG", "INFO", "WARN", "ERROR"};
      std::fprintf(stderr, "[fw %s] %.*s\n", levels[p.payload[0] & 3], p.len - 1,
                   reinterpret_cast<const char *>(p.payload + 1));
    }
  }

 private:
  trident::proto::Deframer d_;
};

uint64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<uint64_t>(ts.tv_nsec);
}

}  // namespace

int main(int argc, char **argv) {
  const Options opt = parse(argc, argv);
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  signal(SIGPIPE, SIG_IGN);
  signal(SIGUSR1, on_usr1);
  signal(SIGUSR2, on_usr2);

  int slave = -1;
  std::string path;
  const int fd = open_link(opt, &slave, &path);
  if (!opt.link.empty()) {
    unlink(opt.link.c_str());
    if (symlink(path.c_str(), opt.link.c_str()) != 0) {
      std::fprintf(stderr, "trident_fw_host: cannot link %s: %s\n", opt.link.c_str(),
                   std::strerror(errno));
    }
  }
  std::printf("PTY %s\n", path.c_str());
  std::fflush(stdout);

  trident::host::PlantParams pp = opt.plant;
  if (opt.inertia > 0) pp.inertia = opt.inertia;
  trident::host::Plant plant(pp);
  static trident::Firmware fw;  // static: 9 KB of rings stay off the stack
  LogEcho echo;
  std::vector<uint8_t> pending;  // popped from the firmware, not yet accepted by the tty
  constexpr size_t kPendingMax = 4096;
  uint8_t buf[1024];

  const uint64_t period = trident::kControlPeriodUs * 1000ull;
  const uint64_t start = now_ns();
  uint64_t next = start;
  uint64_t ticks = 0;
  uint64_t late = 0;
  bool deaf = false;
  bool forced = false;
  while (!g_stop) {
    if (forced != static_cast<bool>(g_forced)) {
      forced = g_forced;
      plant.set_gamma(1, forced ? -pp.hard_stop : 0.0);
      std::fprintf(stderr, "trident_fw_host: joint 2 %s\n",
                   forced ? "forced to its -100 deg stop" : "put back straight");
    }
    if (deaf != static_cast<bool>(g_deaf)) {
      deaf = g_deaf;
      std::fprintf(stderr, "trident_fw_host: host->firmware line %s\n", deaf ? "cut" : "restored");
    }
    if (opt.duration > 0 && ticks * period >= static_cast<uint64_t>(opt.duration * 1e9)) break;
    // Inbound: only what fits the firmware's rx ring, as loop() does on the Teensy; the rest
    // stays in the pty (the kernel's flow control, USB NAKs on the board), so a flood is
    // slowed down, never cut. A cut line (SIGUSR1) reads and discards everything.
    ssize_t n;
    for (;;) {
      const size_t room = deaf ? sizeof buf : std::min(sizeof buf, fw.rx().free_space());
      if (room == 0 || (n = read(fd, buf, room)) <= 0) break;
      if (!deaf) fw.rx().push(buf, static_cast<size_t>(n));
    }
    const uint32_t now_us = static_cast<uint32_t>((now_ns() - start) / 1000ull);
    const trident::Outputs out = fw.tick(now_us, plant.sensors());
    plant.step(1e-6 * trident::kControlPeriodUs, out);
    // Outbound: the tty may refuse (nobody reading); then the firmware's ring fills and it
    // drops whole frames, as the Teensy does when the USB host stops reading.
    while (pending.size() < kPendingMax) {
      const size_t k = fw.tx().pop(buf, std::min(sizeof buf, kPendingMax - pending.size()));
      if (k == 0) break;
      echo.feed(buf, k);
      pending.insert(pending.end(), buf, buf + k);
    }
    if (!pending.empty()) {
      const ssize_t w = write(fd, pending.data(), pending.size());
      if (w > 0) pending.erase(pending.begin(), pending.begin() + w);
    }
    ++ticks;
    next += period;
    const uint64_t t = now_ns();
    // Late ticks catch up (the firmware's ms clock is its tick count and must keep pace), but
    // after a long stall (stopped, swapped out) resume from now rather than burst through it.
    if (t > next + 200 * period) {
      ++late;
      next = t;
    }
    const timespec ts{static_cast<time_t>(next / 1000000000ull),
                      static_cast<long>(next % 1000000000ull)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  }
  std::fprintf(stderr, "trident_fw_host: %llu ticks, %llu late resyncs, %lu frames dropped, "
               "%u rx errors\n", static_cast<unsigned long long>(ticks),
               static_cast<unsigned long long>(late), static_cast<unsigned long>(fw.tx_dropped()),
               fw.rx_errors());
  if (!opt.link.empty()) unlink(opt.link.c_str());
  if (slave >= 0) close(slave);
  close(fd);
  return 0;
}
