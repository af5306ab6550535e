// Reports of a trajectory on a task, for people (summary, describe) and for files (JSON).

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pi2kcca/tasks/task.hpp"

namespace pi2kcca {

namespace {

std::string number(double value, const char* format = "%.6g") {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, value);
  return buffer;
}

nlohmann::json to_json(const LimitViolation& v) {
  return {{"joint", v.joint},
          {"joint_index", v.joint_index},
          {"kind", v.kind},
          {"unit", v.unit},
          {"start_time", v.start_time},
          {"end_time", v.end_time},
          {"time", v.time},
          {"value", v.value},
          {"limit", v.limit},
          {"excess", v.excess},
          {"description", v.describe()}};
}

}  // namespace

std::string LimitViolation::describe() const {
  std::ostringstream out;
  const std::string u = " " + unit;
  if (kind == "velocity") {
    out << joint << " faster than its velocity limit " << number(std::abs(limit)) << u << " by "
        << number(excess) << u;
  } else {
    out << joint << (kind == "lower" ? " below its lower" : " above its upper") << " limit "
        << number(limit) << u << " by " << number(excess) << u;
  }
  if (start_time == end_time) {
    out << " at " << number(time) << " s";
  } else {
    out << " from " << number(start_time) << " s to " << number(end_time) << " s (worst "
        << number(value) << u << " at " << number(time) << " s)";
  }
  return out.str();
}

std::string TaskReport::to_json(int indent) const {
  nlohmann::json violations = nlohmann::json::array(), velocity = nlohmann::json::array();
  for (const auto& v : joint_limit_violations) violations.push_back(pi2kcca::to_json(v));
  for (const auto& v : velocity_limit_violations) velocity.push_back(pi2kcca::to_json(v));
  // JSON has no NaN: a via point without an orientation is null.
  nlohmann::json orientations = nlohmann::json::array();
  for (double angle : via_orientation_errors_deg)
    orientations.push_back(std::isnan(angle) ? nlohmann::json(nullptr) : nlohmann::json(angle));
  const nlohmann::json out = {{"cost", cost},
                              {"cost_breakdown",
                               {{"acceleration", cost_breakdown.acceleration},
                                {"forcing", cost_breakdown.forcing},
                                {"via", cost_breakdown.via},
                                {"end", cost_breakdown.end},
                                {"limits", cost_breakdown.limits},
                                {"total", cost_breakdown.total()}}},
                              {"via_errors_mm", via_errors_mm},
                              {"via_orientation_errors_deg", orientations},
                              {"end_error_mm", end_error_mm},
                              {"within_tolerances", within_tolerances},
                              {"joint_limit_violations", violations},
                              {"velocity_limit_violations", velocity}};
  return out.dump(indent);
}

std::string TaskReport::summary() const {
  std::ostringstream out;
  out << "cost J = " << number(cost, "%.4e") << " (acceleration "
      << number(cost_breakdown.acceleration, "%.3e") << ", forcing "
      << number(cost_breakdown.forcing, "%.3e") << ", via " << number(cost_breakdown.via, "%.3e")
      << ", end " << number(cost_breakdown.end, "%.3e");
  if (cost_breakdown.limits > 0) out << ", limits " << number(cost_breakdown.limits, "%.3e");
  out << ")\n";
  for (size_t v = 0; v < via_errors_mm.size(); ++v) {
    out << "via point " << v + 1 << ": " << number(via_errors_mm[v], "%.3f") << " mm from target";
    if (v < via_orientation_errors_deg.size() && !std::isnan(via_orientation_errors_deg[v]))
      out << ", " << number(via_orientation_errors_deg[v], "%.3f") << " deg from its orientation";
    out << "\n";
  }
  out << "end point: " << number(end_error_mm, "%.3f") << " mm from target\n";
  out << "within the task's tolerances: " << (within_tolerances ? "yes" : "no") << "\n";
  const auto list = [&out](const char* what, const std::vector<LimitViolation>& violations) {
    out << what << ": ";
    if (violations.empty())
      out << "none violated\n";
    else
      out << violations.size() << " violation(s)\n";
    for (const auto& v : violations) out << "  " << v.describe() << "\n";
  };
  list("joint limits", joint_limit_violations);
  list("velocity limits", velocity_limit_violations);
  std::string text = out.str();
  text.pop_back();  // no final newline: the caller prints lines
  return text;
}

}  // namespace pi2kcca
