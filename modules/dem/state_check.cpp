// The state check after every step: NaN or a runaway speed stops the run with the body,
// the step and the likely cause; the last good state is kept every 1,000 steps.
#include "engine_impl.hpp"

namespace powderbed::dem {

using engine_detail::elementKey;

void Engine::Impl::checkState() {
  const std::size_t n = b.size();
  const double vmax2 = s.max_speed * s.max_speed;
  // A body that moves more than its radius in one step passes through walls and other
  // bodies unseen (with force_dt, or a max_speed set very high): that is unstable too.
  const double dt2 = dt * dt;
  long long bad = -1;
  // Smallest bad index, so the report does not depend on the thread count.
  std::size_t first = n;
  auto isBad = [&](std::size_t i) {
    const double v2 = b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i] + b.vz[i] * b.vz[i];
    const double w2 = b.wx[i] * b.wx[i] + b.wy[i] * b.wy[i] + b.wz[i] * b.wz[i];
    return !std::isfinite(v2) || !std::isfinite(w2) ||
           !std::isfinite(b.px[i] + b.py[i] + b.pz[i]) || v2 > vmax2 ||
           v2 * dt2 > b.radius[i] * b.radius[i];
  };
  if (parallel) {
#pragma omp parallel for schedule(static) num_threads(threads) reduction(min : first)
    for (std::size_t i = 0; i < n; ++i)
      if (isBad(i)) first = std::min(first, i);
  } else {
    for (std::size_t i = 0; i < n && first == n; ++i)
      if (isBad(i)) first = i;
  }
  if (first < n) bad = static_cast<long long>(first);
  if (bad < 0) {
    if (steps - last_good_step >= 1000 || steps == 0) {
      last_good = b;
      last_good_step = steps;
    }
    return;
  }
  const std::size_t i = static_cast<std::size_t>(bad);
  const double v = std::sqrt(b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i] + b.vz[i] * b.vz[i]);
  std::ostringstream msg;
  msg << bodyKindName(b.kind[i]) << " id " << b.id[i] << " at step " << steps << " (t = " << time
      << " s): ";
  if (!std::isfinite(v))
    msg << "its velocity is not a number";
  else if (v > s.max_speed)
    msg << "its speed " << v << " m/s exceeds max_speed " << s.max_speed << " m/s";
  else
    msg << "at " << v << " m/s it moves " << v * dt << " m in one step, more than its radius "
        << b.radius[i] << " m, and would pass through wl.walls and other particles unseen";
  const double g = std::hypot(s.gravity[0], s.gravity[1], s.gravity[2]);
  if (!(g * dt <= s.max_speed)) {
    // Not the step's fault: gravity alone takes a body past max_speed in one step.
    msg << ". Cause: the gravity (|g| = " << g << " m/s^2) alone speeds a body up by " << g * dt
        << " m/s in one step, past max_speed " << s.max_speed
        << " m/s; set a gravity near 9.81 m/s^2";
  } else {
    msg << ". Likely cause: the time step (" << dt << " s; stable estimate "
        << ruleTimeStep(b, mats, s.dt_rule, s.dt_fraction)
        << " s) is too large for the contact stiffness";
    if (max_initial_overlap > 0.05)
      msg << ", or particles were created overlapping (largest initial overlap "
          << 100 * max_initial_overlap << " % of a radius)";
  }
  msg << ". The state at step " << last_good_step << " is kept.";
  throw EngineError(msg.str(), b.id[i]);
}

}  // namespace powderbed::dem
