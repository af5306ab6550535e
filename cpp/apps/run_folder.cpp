#include "run_folder.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "json_text.hpp"
#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/common/files.hpp"
#include "pi2kcca/common/sha256.hpp"
#include "pi2kcca/dmp/dmp_io.hpp"
#include "pi2kcca/version.hpp"

namespace pi2kcca::demo {

namespace {

using Json = nlohmann::ordered_json;

// runs.RUN_FORMAT and runs.FORMAT_VERSION of the Python package.
constexpr const char* kRunFormat = "pi2kcca.run";
// pi2kcca.records.RUN_FORMAT_VERSION: version 2 added `evaluator` ("model", or "robot" for a
// task with an actual robot), `start` and `robot_seed`.
constexpr int kRunFormatVersion = 2;

template <typename Vector>
Json list(const Vector& values) {
  Json out = Json::array();
  for (Eigen::Index i = 0; i < values.size(); ++i) out.push_back(values[i]);
  return out;
}

Json list(const std::vector<double>& values) { return Json(values); }

// A matrix as its rows (numpy's tolist()).
template <typename Matrix>
Json rows(const Matrix& m) {
  Json out = Json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) out.push_back(list(m.row(r)));
  return out;
}

// optimizer.history of the bindings (bind_pi2.cpp): the same keys, in the same order, under
// the same conditions (exploration_scale with step-size control, the outer loop's with KCCA).
Json history_json(const Optimizer& optimizer) {
  const std::vector<IterationRecord>& h = optimizer.history();
  const auto column = [&h](auto value) {
    Json out = Json::array();
    for (const IterationRecord& r : h) out.push_back(value(r));
    return out;
  };
  Json out = Json::object();
  out["noise_free_cost"] = column([](const IterationRecord& r) { return r.noise_free_cost; });
  out["best_cost"] = column([](const IterationRecord& r) { return r.best_cost; });
  out["mean_cost"] = column([](const IterationRecord& r) { return r.mean_cost; });
  if (optimizer.config().step_size_control != StepSizeControl::kNone)
    out["exploration_scale"] =
        column([](const IterationRecord& r) { return r.exploration_scale; });
  if (optimizer.config().mean_acceptance != MeanAcceptance::kAlways)
    out["accepted_cost"] = column([](const IterationRecord& r) { return r.accepted_cost; });
  if (optimizer.outer_loop() != nullptr) {
    out["mode"] = column([](const IterationRecord& r) { return to_string(r.mode); });
    out["decline_rate"] = column([](const IterationRecord& r) { return r.decline_rate; });
    out["correlations"] = column([](const IterationRecord& r) { return list(r.correlations); });
    out["kcca_fallback"] = column([](const IterationRecord& r) { return r.kcca_fallback; });
    out["note"] = column([](const IterationRecord& r) { return r.note; });
    out["null_levels"] = column([](const IterationRecord& r) { return list(r.null_levels); });
    out["gate_open"] = column([](const IterationRecord& r) {
      Json open = Json::array();
      for (Eigen::Index d = 0; d < r.gate_open.size(); ++d) open.push_back(bool(r.gate_open[d]));
      return open;
    });
    out["shift_size"] = column([](const IterationRecord& r) { return list(r.shift_size); });
    out["shift_cosine"] = column([](const IterationRecord& r) { return list(r.shift_cosine); });
  }
  return out;
}

Json optional_json(const std::optional<double>& value) {
  return value ? Json(*value) : Json(nullptr);
}

// plan.config_to_dict of the Python package: every property of the bindings' OptimizerConfig
// by its name, sorted (bind_pi2.cpp gives the names; the test compares the two dicts whole, so
// an option added to the bindings and not here fails it).
Json options_json(const OptimizerConfig& c) {
  Json initial = Json::array();
  for (const Eigen::MatrixXd& s : c.initial_covariances) initial.push_back(rows(s));
  const auto& kernel = c.kcca.kcca.kernel;
  return Json{
      {"algorithm", algorithm_name(c.algorithm)},
      {"control_cost", c.control_cost.size() == 0 ? Json(nullptr) : rows(c.control_cost)},
      {"cost_to_go", cost_to_go_name(c.cost_to_go)},
      {"covariance_ceiling", c.covariance_ceiling},
      {"covariance_floor", c.covariance_floor},
      {"covariance_learning_rate", c.covariance_learning_rate},
      {"covariance_samples",
       c.covariance_samples == CovarianceSamples::kExploration ? "exploration" : "corrections"},
      {"credit", credit_name(c.credit)},
      {"exploration", c.exploration},
      {"initial_covariances", initial},
      {"kcca_best", c.kcca.best},
      {"kcca_buffer_iterations", c.kcca.buffer_iterations},
      {"kcca_components", c.kcca.kcca.n_components},
      {"kcca_control", to_string(c.kcca.control)},
      {"kcca_degree", kernel.degree},
      {"kcca_deviations", c.kcca.deviations},
      {"kcca_gate", c.kcca.gate},
      {"kcca_gate_quantile", c.kcca.gate_quantile},
      {"kcca_joint1_cma", c.kcca.joint1_cma},
      {"kcca_kernel", to_string(kernel.type)},
      {"kcca_offset", kernel.offset},
      {"kcca_predicted_fraction", c.kcca.predicted_fraction},
      {"kcca_regularisation", c.kcca.kcca.regularisation},
      {"kcca_samples", to_string(c.kcca.samples)},
      {"kcca_shrink", c.kcca.shrink},
      {"kcca_t_max", c.kcca.t_max},
      {"kcca_t_min", c.kcca.t_min},
      {"kcca_time_stride", c.kcca.time_stride},
      {"kcca_whiten", c.kcca.whiten},
      {"kcca_width", optional_json(kernel.width)},
      {"lambda_", c.softmax.lambda},
      {"mean_acceptance", mean_acceptance_name(c.mean_acceptance)},
      {"n_elites", c.n_elites},
      {"n_rollouts", c.n_rollouts},
      {"normalise_costs", c.softmax.normalise},
      {"seed", c.seed},
      {"sharpness", c.softmax.sharpness},
      {"step_size_control", step_size_control_name(c.step_size_control)},
      {"step_size_decay", c.step_size_decay},
      {"step_size_max", c.step_size_max},
      {"step_size_rate", c.step_size_rate},
      {"step_size_target", c.step_size_target},
      {"time_varying_noise", c.time_varying_noise},
  };
}

// runs.success_record.
Json success_json(const SuccessTracker& success, const Task& task) {
  const Tolerances& t = task.tolerances();
  const auto first = success.first_iteration();
  const auto rollouts = success.rollouts_to_success();
  return Json{
      {"tolerances",
       {{"via_mm", t.via_mm}, {"end_mm", t.end_mm}, {"orientation_deg", t.orientation_deg}}},
      {"first_iteration", first ? Json(*first) : Json(nullptr)},
      {"rollouts_to_success", rollouts ? Json(*rollouts) : Json(nullptr)},
      {"at_end", success.at_end()},
      {"max_via_error_curve_mm", list(success.max_via_error_curve_mm())},
      {"end_error_curve_mm", list(success.end_error_curve_mm())},
  };
}

// The text as Python's Path.read_text gives it (universal newlines): "\r\n" and a lone "\r"
// read as "\n".
std::string universal_newlines(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '\r') {
      out += text[i];
    } else {
      out += '\n';
      if (i + 1 < text.size() && text[i + 1] == '\n') ++i;
    }
  }
  return out;
}

// shlex.quote: a word of safe characters as it is, anything else in single quotes.
std::string shell_quote(const std::string& word) {
  if (word.empty()) return "''";
  bool safe = true;
  for (const char c : word) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    std::string_view("_@%+=:,./-").find(c) != std::string_view::npos;
    safe = safe && ok;
  }
  if (safe) return word;
  std::string out = "'";
  for (const char c : word) out += c == '\'' ? std::string("'\"'\"'") : std::string(1, c);
  return out + "'";
}

std::string join_path(const std::string& folder, const std::string& name) {
  return (std::filesystem::path(folder) / name).string();
}

// report.export_policy's trajectory.csv and trajectory.json of `movement`: the header
// time,J_position...,J_velocity...,J_acceleration..., then one row per step; the JSON of
// trajectory_msgs/JointTrajectory's layout with the run's `meta` after the format. Floats as
// Python's repr, so that both files are the bytes export_policy writes.
void write_trajectory(const std::string& folder, const Task& task, const Trajectory& movement,
                      const Json& meta) {
  const std::vector<std::string>& names = task.joint_names();
  const std::vector<std::string>& types = task.chain().joint_types();
  const Eigen::Index steps = movement.times.size();
  const auto d = static_cast<Eigen::Index>(names.size());
  const auto repr = [](double x) { return python_repr(x); };
  const auto number = [](double x) { return json_float(x, FloatStyle::kRepr); };

  std::string csv = "time";
  for (const char* what : {"_position", "_velocity", "_acceleration"})
    for (const std::string& name : names) csv += "," + name + what;
  csv += "\n";
  for (Eigen::Index i = 0; i < steps; ++i) {
    csv += repr(movement.times[i]);
    for (const RowMatrixXd* part : {&movement.positions, &movement.velocities,
                                    &movement.accelerations})
      for (Eigen::Index j = 0; j < d; ++j) csv += "," + repr((*part)(i, j));
    csv += "\n";
  }
  write_file_atomically(join_path(folder, "trajectory.csv"), csv);

  Json head = {{"format", "pi2kcca.trajectory"}, {"format_version", 1}};
  for (const auto& item : meta.items()) head[item.key()] = item.value();
  head["joint_names"] = names;
  Json units = Json::object();
  for (Eigen::Index j = 0; j < d; ++j)
    units[names[j]] = static_cast<std::size_t>(j) < types.size() && types[j] == "prismatic"
                          ? "m"
                          : "rad";
  head["units"] = units;
  head["time_unit"] = "s";
  std::string text = dump(head, FloatStyle::kRepr);
  text.pop_back();  // the closing brace: the points follow
  text += ", \"points\": [";
  for (Eigen::Index i = 0; i < steps; ++i) {
    text += i ? ", " : "";
    text += "{\"time_from_start\": " + number(movement.times[i]);
    const std::pair<const char*, const RowMatrixXd*> parts[] = {
        {"positions", &movement.positions},
        {"velocities", &movement.velocities},
        {"accelerations", &movement.accelerations}};
    for (const auto& [key, part] : parts) {
      text += std::string(", \"") + key + "\": [";
      for (Eigen::Index j = 0; j < d; ++j) text += (j ? ", " : "") + number((*part)(i, j));
      text += "]";
    }
    text += "}";
  }
  write_file_atomically(join_path(folder, "trajectory.json"), text + "]}\n");
}

}  // namespace

Json run_record(const Task& task, const RunSettings& settings, const Optimizer& optimizer,
                const SuccessTracker& success, double final_cost, const TaskReport& report,
                const ActualRobot* robot) {
  // runs.execute_run: the learning curve is J of the mean each iteration sampled around (J
  // after p updates, p = 0 .. P - 1), then J after the last update.
  Json curve = Json::array();
  for (const IterationRecord& r : optimizer.history()) curve.push_back(r.noise_free_cost);
  curve.push_back(final_cost);
  const double j0 = curve.front().get<double>();
  Json overrides = Json::object();
  if (settings.exploration) overrides["exploration"] = *settings.exploration;
  if (settings.paper_update) overrides["mean_acceptance"] = "always";
  Json record = Json{
      {"format", kRunFormat},
      {"format_version", kRunFormatVersion},
      {"pi2kcca_version", kVersion},
      {"task", task.name()},
      {"task_sha256", task_sha256(task)},
      {"algorithm", algorithm_name(optimizer.config().algorithm)},
      {"repeat", 0},
      {"seed", settings.seed},
      {"iterations", settings.iterations},
      {"option_overrides", overrides},
      {"snapshot_iterations", Json::array()},
      {"options", options_json(optimizer.config())},
      {"initial_cost", j0},
      {"final_cost", final_cost},
      {"decline_rate", j0 > 0 ? Json((j0 - final_cost) / j0) : Json(nullptr)},
      {"learning_curve", curve},
      {"via_errors_mm", list(report.via_errors_mm)},
      {"end_error_mm", report.end_error_mm},
      {"within_tolerances", report.within_tolerances},
      {"success", success_json(success, task)},
      {"joint_limit_violations", report.joint_limit_violations.size()},
      {"velocity_limit_violations", report.velocity_limit_violations.size()},
      {"evaluation", Json::parse(report.to_json())},
      {"history", history_json(optimizer)},
      {"final_weights", rows(optimizer.mean())},
      {"snapshots", Json::object()},
      {"evaluator", robot != nullptr ? "robot" : "model"},
  };
  // RunRecord.to_json: the optional fields only where they are set, in the dataclass's order.
  if (settings.start != WarmStart::kDemonstration)
    record["start"] = warm_start_name(settings.start);
  if (robot != nullptr) {
    // The seed the robot was drawn from (the file's, if it fixes one), and
    // RobotEvaluator.report's `measured`: what the model predicts for the final mean.
    record["robot_seed"] = robot->seed();
    const TipErrors planned = task.tip_errors(optimizer.mean());
    record["measured"] = Json{{"model_via_errors_mm", list(planned.via_mm)},
                              {"model_end_error_mm", planned.end_mm}};
  }
  record["command"] = settings.command;
  return record;
}

std::string task_sha256(const Task& task) { return sha256_hex(universal_newlines(task.toml())); }

std::string command_line(const std::string& program, int argc, char** argv) {
  std::string out = program;
  for (int i = 1; i < argc; ++i) out += " " + shell_quote(argv[i]);
  return out;
}

void prepare_folder(const std::string& folder) {
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  if (error) fail("cannot write to the output folder ", folder, ": ", error.message());
  if (!std::filesystem::is_directory(folder, error))
    fail("cannot write to the output folder ", folder, ": it is not a folder");
  const std::string probe = join_path(folder, ".write-test." + std::to_string(::getpid()));
  std::FILE* file = std::fopen(probe.c_str(), "wb");
  if (file == nullptr)
    fail("cannot write to the output folder ", folder, ": ",
         std::error_code(errno, std::generic_category()).message());
  std::fclose(file);
  std::remove(probe.c_str());
}

void write_record(const std::string& path, const Json& record) {
  write_file_atomically(path, dump(record, FloatStyle::kDigits17) + "\n");
}

std::vector<std::string> write_run_folder(const std::string& folder, const Task& task,
                                          const Json& record, const Eigen::MatrixXd& weights) {
  write_record(join_path(folder, "run.json"), record);
  // export_policy: the task's DMP with the learned weights, saved with the joint names, and
  // its movement on the task's grid.
  Dmp dmp = task.dmp();
  dmp.set_weights(weights);
  save_dmp(dmp, join_path(folder, "dmp.json"), task.joint_names());
  // The meta data `pi2kcca run` gives export_policy.
  Json meta = {{"task", record["task"]},
                     {"algorithm", record["algorithm"]},
                     {"seed", record["seed"]},
                     {"iterations", record["iterations"]},
                     {"final_cost", record["final_cost"]}};
  if (record["evaluator"] != "model") meta["evaluator"] = record["evaluator"];
  write_trajectory(folder, task, dmp.rollout(task.grid()), meta);
  return {"run.json", "dmp.json", "trajectory.csv", "trajectory.json"};
}

}  // namespace pi2kcca::demo
