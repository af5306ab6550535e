#include "pi2kcca/common/checks.hpp"

#include <unistd.h>

#include <Eigen/LU>

#include <algorithm>
#include <cstdio>

#include "pi2kcca/common/hot_loop.hpp"

namespace pi2kcca {

// x * 0 is 0 for a finite x and NaN for inf or NaN, so the sums stay 0 exactly when every entry
// is finite; in which order they are added does not change that. Four vector sums side by side,
// so that each addition need not wait for the one before.
PI2KCCA_HOT_LOOP bool all_finite(const double* data, std::ptrdiff_t n) {
  simd::Vec4 s0 = {0.0, 0.0, 0.0, 0.0}, s1 = s0, s2 = s0, s3 = s0;
  std::ptrdiff_t i = 0;
  for (; i + 16 <= n; i += 16) {
    s0 += simd::load(data + i) * 0.0;
    s1 += simd::load(data + i + 4) * 0.0;
    s2 += simd::load(data + i + 8) * 0.0;
    s3 += simd::load(data + i + 12) * 0.0;
  }
  double rest = 0.0;
  for (; i < n; ++i) rest += data[i] * 0.0;
  const simd::Vec4 sum = (s0 + s1) + (s2 + s3);
  return sum[0] + sum[1] + sum[2] + sum[3] + rest == 0.0;
}

void require_rotation(const Eigen::Matrix3d& r, const std::string& name) {
  require_finite(r, name);
  require((r.transpose() * r - Eigen::Matrix3d::Identity()).norm() < 1e-6 && r.determinant() > 0,
          name, " must be a rotation matrix (orthonormal, determinant +1)");
}

double max_workspace_bytes() {
  constexpr double kCap = 16.0 * 1024 * 1024 * 1024;
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  if (pages <= 0 || page <= 0) return kCap;
  return std::min(kCap, 0.5 * static_cast<double>(pages) * static_cast<double>(page));
}

void require_workspace(double bytes, const std::string& what) {
  const double limit = max_workspace_bytes();
  if (bytes <= limit) return;
  char needed[32], allowed[32];
  std::snprintf(needed, sizeof needed, "%.3g", bytes / 1e9);
  std::snprintf(allowed, sizeof allowed, "%.3g", limit / 1e9);
  fail(what, " needs ", needed, " GB of buffers; pi2kcca allocates at most ", allowed,
       " GB for one object (16 GiB, or half of this machine's memory)");
}

}  // namespace pi2kcca
