#include "pi2kcca/common/time_grid.hpp"

#include <cmath>
#include <cstdio>

#include "pi2kcca/common/checks.hpp"

namespace pi2kcca {

namespace {
// Grid points are compared with a tolerance far below any sensible dt but far above the
// rounding error of n * dt, so that 1.8 s on a 0.01 s grid is step 180, not an error.
constexpr double kGridTolerance = 1e-9;
}  // namespace

TimeGrid::TimeGrid(double duration, double dt) : duration_(duration), dt_(dt) {
  require_finite(dt, "dt");
  require_finite(duration, "duration");
  require(dt > 0.0, "dt must be > 0 s, got ", dt);
  require(duration >= dt, "duration must be at least one time step (dt = ", dt, " s), got ",
          duration);
  const double steps = duration / dt;
  const double whole = std::round(steps);
  require(std::abs(steps - whole) <= kGridTolerance * std::max(1.0, steps),
          "duration (", duration, " s) must be a whole number of time steps dt = ", dt,
          " s; it is ", steps, " steps");
  if (!(whole < 1e8)) {
    // In whole numbers, as the task files state their own limit (kMaxTaskSteps); the message
    // formatting would write 1e8 as "1e+08".
    char steps_text[40];
    std::snprintf(steps_text, sizeof steps_text, "%.0f", whole);
    fail("duration / dt = ", steps_text,
         " steps is more than the 99999999 a time grid holds (task files allow 1000000)");
  }
  n_steps_ = static_cast<int>(whole) + 1;
}

int TimeGrid::index_of(double t, const char* what) const {
  require_finite(t, what);
  require(t >= -kGridTolerance * dt_ && t <= duration_ + kGridTolerance * dt_, what, " ", t,
          " s is outside the movement [0, ", duration_, "] s");
  const double steps = t / dt_;
  const double whole = std::round(steps);
  require(std::abs(steps - whole) <= kGridTolerance * std::max(1.0, steps), what, " ", t,
          " s is not on the time grid (dt = ", dt_, " s); nearest grid times are ",
          std::floor(steps) * dt_, " s and ", std::ceil(steps) * dt_, " s");
  return static_cast<int>(whole);
}

}  // namespace pi2kcca
