#include "pulse.h"

#include <cmath>

namespace trident {

const char *pulse_reject_reason(const PulseSpec &spec, const PulseLimits &limits) {
  if (!std::isfinite(spec.gamma_max) || !std::isfinite(spec.omega_c) ||
      !std::isfinite(spec.omega_e) || !std::isfinite(spec.rest_time)) {
    return "a pulse field is not a finite number";
  }
  if (!(spec.gamma_max > 0.0f && spec.gamma_max <= limits.gamma_max)) {
    return "gamma_max outside (0, joint limit]";
  }
  if (spec.omega_c == 0.0f) {
    return "omega_c is 0: its sign sets the direction";
  }
  // Exact, on the binary32 values (protocol.md 3): a double the host validated against the
  // no-load speed rounds to at most OMEGA_MAX (0x429D6DBF), so no slack is needed.
  const float omega_max = limits.omega_max;
  if (std::fabs(spec.omega_c) > omega_max) {
    return "|omega_c| exceeds the motor no-load speed";
  }
  if (!(spec.omega_e > 0.0f && spec.omega_e <= omega_max)) {
    return "omega_e outside (0, no-load speed]";
  }
  if (!(spec.rest_time >= 0.0f && spec.rest_time <= limits.rest_max)) {
    return "rest_time outside [0, 60] s";
  }
  return nullptr;
}

PulseProfile::PulseProfile(const PulseSpec &spec) : spec_(spec) {
  const float wc = std::fabs(spec.omega_c);
  t_compress_end_ = wc > 0.0f ? spec.gamma_max / wc : 0.0f;
  t_extend_end_ = t_compress_end_ + (spec.omega_e > 0.0f ? spec.gamma_max / spec.omega_e : 0.0f);
}

PulseSample PulseProfile::sample(float t) const {
  const float sign = spec_.omega_c < 0.0f ? -1.0f : 1.0f;
  if (t < t_compress_end_) {
    return {spec_.omega_c * t, spec_.omega_c, Phase::kCompressing};
  }
  if (t < t_extend_end_) {
    const float g = spec_.gamma_max - spec_.omega_e * (t - t_compress_end_);
    return {sign * g, -sign * spec_.omega_e, Phase::kExtending};
  }
  if (t < duration()) {
    return {0.0f, 0.0f, Phase::kResting};
  }
  return {0.0f, 0.0f, Phase::kDone};
}

bool PulseRunner::active() const {
  return armed_ || phase_ == Phase::kCompressing || phase_ == Phase::kExtending ||
         phase_ == Phase::kResting;
}

bool PulseRunner::start(const PulseSpec &spec) {
  if (active()) {
    return false;
  }
  profile_ = PulseProfile(spec);
  armed_ = true;
  return true;
}

size_t PulseRunner::step(float dt, PulseSample *out, PhaseChange *changes) {
  size_t n = 0;
  *out = {0.0f, 0.0f, phase_};
  if (armed_) {
    armed_ = false;
    ticks_ = 0;
    phase_ = Phase::kCompressing;
    changes[n++] = {id(), phase_};
  } else if (active()) {
    ++ticks_;
  } else {
    return 0;
  }
  const PulseSample s = profile_.sample(static_cast<float>(ticks_) * dt);
  // Report every phase passed, even one shorter than a control period.
  while (phase_ != s.phase) {
    phase_ = static_cast<Phase>(static_cast<uint8_t>(phase_) + 1);
    changes[n++] = {id(), phase_};
  }
  *out = s;
  return n;
}

bool PulseRunner::abort() {
  if (!active()) {
    return false;
  }
  armed_ = false;
  phase_ = Phase::kAborted;
  return true;
}

}  // namespace trident
