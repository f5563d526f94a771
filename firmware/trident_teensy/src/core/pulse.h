// Triangular joint-angle pulse (docs/model.md#command) and the runner that steps
// one pulse through its phases at the control rate.
#pragma once

#include <cstddef>
#include <cstdint>

namespace trident {

// Protocol `Phase`; 1..5 equal the trident_msgs/PulseStatus constants.
enum class Phase : uint8_t {
  kIdle = 0,  // no pulse yet
  kCompressing = 1,
  kExtending = 2,
  kResting = 3,
  kDone = 4,
  kAborted = 5,
};

struct PulseSpec {
  uint32_t id = 0;
  float gamma_max = 0.0f;  // [rad], > 0
  float omega_c = 0.0f;    // [rad/s], signed; + bends links 1-2 convex left (jump goes left)
  float omega_e = 0.0f;    // [rad/s], > 0
  float rest_time = 0.0f;  // [s], >= 0
};

struct PulseSample {
  float gamma_c;    // commanded joint-1 angle [rad]; joint 2 gets -gamma_c
  float omega_cmd;  // d(gamma_c)/dt [rad/s]: +omega_c, -omega_e*sgn(omega_c), 0
  Phase phase;
};

struct PulseLimits {
  float gamma_max;  // [rad], joint_limit_hi
  float omega_max;  // [rad/s], no-load speed at the supply voltage
  float rest_max;   // [s]
};

// Why `spec` may not run, or nullptr when it may (protocol.md "Commands", step 4).
const char *pulse_reject_reason(const PulseSpec &spec, const PulseLimits &limits);

class PulseProfile {
 public:
  PulseProfile() : PulseProfile(PulseSpec{}) {}
  explicit PulseProfile(const PulseSpec &spec);
  // Command at `t` [s] since the pulse start; kDone (gamma_c = 0) from duration() on.
  PulseSample sample(float t) const;
  float duration() const { return t_extend_end_ + spec_.rest_time; }
  const PulseSpec &spec() const { return spec_; }

 private:
  PulseSpec spec_;
  float t_compress_end_;
  float t_extend_end_;
};

// A phase entered by the pulse `id`.
struct PhaseChange {
  uint32_t id;
  Phase phase;
};

// Runs one pulse at a time; a new pulse is refused while one is active (the host queues).
class PulseRunner {
 public:
  // Most phase changes one step() can report: every phase of a pulse shorter than a tick.
  static constexpr size_t kMaxStepChanges = 4;

  // Arm `spec` to start on the next step(); false while a pulse is active.
  bool start(const PulseSpec &spec);
  // Advance one control period `dt` [s]: the command goes to `out`, every phase entered (in
  // order, none skipped, RESTING also for rest_time = 0) to `changes`. Returns their count.
  size_t step(float dt, PulseSample *out, PhaseChange *changes);
  // Stop the active pulse; true (and the phase is kAborted) if there was one.
  bool abort();
  bool active() const;
  uint32_t id() const { return profile_.spec().id; }  // running or last pulse, 0 before any
  Phase phase() const { return phase_; }

 private:
  PulseProfile profile_;
  bool armed_ = false;
  uint32_t ticks_ = 0;  // steps since the start: t = ticks*dt has no accumulated rounding
  Phase phase_ = Phase::kIdle;
};

}  // namespace trident
