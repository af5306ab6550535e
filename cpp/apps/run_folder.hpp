#pragma once
// The demo's output: the run folder of `pi2kcca run`, from the C++ core alone. The record
// (run.json) has the format "pi2kcca.run", version 2, of the Python package, with every key
// runs.run writes (the same names, meanings and shapes) and the command line; the
// policy files are report.export_policy's (dmp.json by the core's save_dmp, trajectory.csv and
// trajectory.json). No figures: they are drawn by matplotlib, which the demo does without.
// tests/python/test_determinism.py checks that the record reads back with runs.read_run_record
// and equals the Python record of the same run, and that `pi2kcca animate` takes the folder.

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pi2kcca/pi2/optimizer.hpp"
#include "pi2kcca/tasks/actual_robot.hpp"
#include "pi2kcca/tasks/success.hpp"
#include "pi2kcca/tasks/task.hpp"

namespace pi2kcca::demo {

/// What the run was asked for: the part of the record that plan.RunSpec.settings() writes in
/// Python (the demo's runs are repeat 0 and take no snapshots).
struct RunSettings {
  std::uint64_t seed = 0;
  int iterations = 0;
  /// --exploration and --paper-update, the optimiser options the demo takes (the record's
  /// option_overrides: exploration, and mean_acceptance "always").
  std::optional<double> exploration;
  bool paper_update = false;
  /// Where the run started (--warm-start, else the task's [learning] warm_start): the record's
  /// `start`, written for a warm start only (none for the demonstration, as in Python).
  WarmStart start = WarmStart::kDemonstration;
  /// The command line, as a shell would take it back ("pi2kcca_demo TASK --seed 3 ...").
  std::string command;
};

/// The record of a finished run of `optimizer` (its history is the run's) on `task`:
/// `success` observed the mean after every update, `final_cost` is J of the final mean and
/// `report` the report of its movement. `robot`: the task's actual robot that executed the
/// roll-outs (then `success` and `report` are that robot's, and the record is the one of
/// evaluators.RobotEvaluator: evaluator "robot", its robot_seed, and as `measured` the errors
/// the planning model predicts for the final mean); null for a run on the model.
nlohmann::ordered_json run_record(const Task& task, const RunSettings& settings,
                                  const Optimizer& optimizer, const SuccessTracker& success,
                                  double final_cost, const TaskReport& report,
                                  const ActualRobot* robot = nullptr);

/// SHA-256 of the task's TOML text as the Python package computes it (TaskSource.sha256): the
/// text as Python reads it, with universal newlines (CRLF and lone CR become LF).
std::string task_sha256(const Task& task);

/// `argv` as one command line, every argument quoted like Python's shlex.quote, after the
/// program's name `program`.
std::string command_line(const std::string& program, int argc, char** argv);

/// Creates `folder` (and its parents) and checks that a file can be written there, before a
/// run; std::invalid_argument naming the folder and the reason otherwise.
void prepare_folder(const std::string& folder);

/// Writes `record` as JSON (floats to 17 significant digits) to `path`, atomically.
void write_record(const std::string& path, const nlohmann::ordered_json& record);

/// Writes the run folder: run.json (`record`), then dmp.json, trajectory.csv and
/// trajectory.json of the task's DMP with the final weights, each file atomically (a
/// temporary file, then renamed). Returns the files' names in the order written.
std::vector<std::string> write_run_folder(const std::string& folder, const Task& task,
                                          const nlohmann::ordered_json& record,
                                          const Eigen::MatrixXd& weights);

}  // namespace pi2kcca::demo
