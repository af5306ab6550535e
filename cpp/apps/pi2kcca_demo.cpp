// pi2kcca_demo: the C++ core on its own, without Python. Runs one via-point task end to end,
// as `pi2kcca run` does: loads it (a preset embedded in the library, or a TOML task file),
// starts from the task's start (the demonstration's DMP, or the warm start its [learning]
// warm_start or --warm-start names, computed here: model_warm_start or kinematic_warm_start),
// improves it with one of the four algorithms (the core's Optimizer::step() and
// SuccessTracker, the loop of the Python package's runs.run), prints the noise-free cost after
// every iteration, then the Cartesian via-point and end-point errors of the learned movement.
// A task with an actual robot ([robot.actual], the gap presets) is run as the Python package's
// evaluators.RobotEvaluator runs it: the robot is drawn from the run's seed (as `pi2kcca run
// --seed S` draws it), every roll-out's cost and the success are measured on that robot, and the
// errors printed are its tool's, beside what the planning model predicts.
//
//   pi2kcca_demo [TASK] [--algorithm A] [--iterations N] [--seed S] [--exploration X]
//                [--warm-start W] [--output DIR | --output FILE.json]
//
// TASK is a preset name (scara-two-via by default) or a task file. Mistakes are one line on
// stderr and exit status 2. --output DIR writes the run folder of `pi2kcca run` (run_folder.hpp):
// run.json, a run record of the format "pi2kcca.run" with every key of the Python package's,
// and the learned policy as dmp.json, trajectory.csv and trajectory.json, so that `pi2kcca
// animate DIR` and `pi2kcca simulate DIR` take it; `pi2kcca run` draws figures besides, the demo
// does not. A path ending in .json writes the record alone to that file (the demo's first
// --output form, now in the "pi2kcca.run" format). Numbers have 17 significant digits, so they
// read back bit for bit: the same task, algorithm, seed and start give the same record from
// `pi2kcca run` (tests/python/test_determinism.py).

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <optional>
#include <stdexcept>
#include <string>

#include "pi2kcca/pi2kcca.hpp"
#include "run_folder.hpp"

namespace {

constexpr const char* kUsage =
    "usage: pi2kcca_demo [TASK] [--algorithm A] [--iterations N] [--seed S] [--exploration X]\n"
    "                    [--warm-start W] [--paper-update] [--output DIR | --output FILE.json]\n"
    "  TASK           a preset (`pi2kcca tasks` lists them: scara-one-via, scara-two-via,\n"
    "                 sawyer-one-via, their -task twins and the -gap presets) or a task file\n"
    "                 (default: scara-two-via)\n"
    "  --algorithm    pi2, pi2_cma, pi2_kcca or pi2_cma_kcca (default: pi2_cma_kcca)\n"
    "  --iterations   updates (default: the task's, 80 for the presets)\n"
    "  --seed         the optimiser's seed, and the draw of the task's actual robot where its\n"
    "                 file has one ([robot.actual], the -gap presets; default: 0)\n"
    "  --exploration  lambda_init (default: the task's)\n"
    "  --paper-update Eq. (4) for every mean, as the paper writes it (mean_acceptance always;\n"
    "                 the default is elitist_update, as `pi2kcca run`'s)\n"
    "  --warm-start   where learning starts: demonstration (the demonstration's DMP), model\n"
    "                 (the task's cost minimised on the planning model) or kinematic (the\n"
    "                 minimum-jerk path through the via configurations); default: the task\n"
    "                 file's [learning] warm_start (model for the -gap presets, the\n"
    "                 demonstration for the others)\n"
    "  --output       also write the run folder of `pi2kcca run` to DIR: run.json (the run\n"
    "                 record, format pi2kcca.run), dmp.json, trajectory.csv and trajectory.json\n"
    "                 (no figures); `pi2kcca animate DIR` and `pi2kcca simulate DIR` take it.\n"
    "                 A path ending in .json gets the run record alone. Numbers are exact to\n"
    "                 the last bit (17 significant digits)\n"
    "On a task with an actual robot every roll-out, the cost J and the success are measured on\n"
    "that robot (drawn from --seed), as `pi2kcca run` measures them; the final errors are its\n"
    "tool's, with the planning model's prediction beside them.\n";

// A mistake on the command line: reported as one line, exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::uint64_t parse_unsigned(const std::string& flag, const std::string& text, bool positive) {
  errno = 0;
  char* end = nullptr;
  const unsigned long long value = std::strtoull(text.c_str(), &end, 10);
  if (text.empty() || text[0] == '-' || *end != '\0' || errno == ERANGE || (positive && !value))
    throw UsageError(flag + ": expected a whole number" + (positive ? " >= 1" : "") + ", got '" +
                     text + "'");
  return value;
}

double parse_double(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0')
    throw UsageError(flag + ": expected a number, got '" + text + "'");
  return value;
}

struct Options {
  std::string task = "scara-two-via";
  std::string algorithm = "pi2_cma_kcca";
  std::optional<int> iterations;
  std::uint64_t seed = 0;
  std::optional<double> exploration;
  std::optional<pi2kcca::WarmStart> warm_start;
  bool paper_update = false;
  std::optional<std::string> output;
};

// The --warm-start names, those of `pi2kcca run --warm-start` (warm_start_name).
pi2kcca::WarmStart parse_warm_start(const std::string& text) {
  for (const pi2kcca::WarmStart start :
       {pi2kcca::WarmStart::kDemonstration, pi2kcca::WarmStart::kModel,
        pi2kcca::WarmStart::kKinematic})
    if (text == pi2kcca::warm_start_name(start)) return start;
  throw UsageError("--warm-start: expected demonstration, model or kinematic, got '" + text +
                   "'");
}

// Returns false when --help was asked for.
bool parse(int argc, char** argv, Options& options) {
  bool have_task = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw UsageError(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      return false;
    } else if (arg == "--algorithm") {
      options.algorithm = value();
      pi2kcca::parse_algorithm(options.algorithm);  // throws, naming the choices
    } else if (arg == "--iterations") {
      const std::uint64_t n = parse_unsigned(arg, value(), true);
      if (n > 1000000) throw UsageError("--iterations: at most 1000000, got " + std::to_string(n));
      options.iterations = static_cast<int>(n);
    } else if (arg == "--seed") {
      options.seed = parse_unsigned(arg, value(), false);
    } else if (arg == "--exploration") {
      options.exploration = parse_double(arg, value());
    } else if (arg == "--warm-start") {
      options.warm_start = parse_warm_start(value());
    } else if (arg == "--paper-update") {
      options.paper_update = true;
    } else if (arg == "--output") {
      options.output = value();
      if (options.output->empty())
        throw UsageError("--output: expected a folder (or a file name ending in .json)");
    } else if (arg.rfind("-", 0) == 0) {
      throw UsageError("unknown option '" + arg + "' (try --help)");
    } else if (have_task) {
      throw UsageError("one task only, got '" + options.task + "' and '" + arg + "'");
    } else {
      options.task = arg;
      have_task = true;
    }
  }
  return true;
}

bool ends_with(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  try {
    if (!parse(argc, argv, options)) {
      std::printf("%s", kUsage);
      return 0;
    }
  } catch (const std::exception& error) {
    std::fprintf(stderr, "pi2kcca_demo: %s\n", error.what());
    return 2;
  }
  try {
    const pi2kcca::Task task = pi2kcca::load_task(options.task);
    pi2kcca::OptimizerConfig config;
    config.algorithm = pi2kcca::parse_algorithm(options.algorithm);
    config.exploration = options.exploration.value_or(task.exploration());
    config.seed = options.seed;
    if (options.paper_update) config.mean_acceptance = pi2kcca::MeanAcceptance::kAlways;
    const int iterations = options.iterations.value_or(task.iterations());
    // The old form, a .json file, takes the record alone; anything else is a run folder,
    // checked before the run so that a folder that cannot be written costs no wait.
    const bool record_only = options.output && ends_with(*options.output, ".json");
    if (options.output && !record_only) pi2kcca::demo::prepare_folder(*options.output);

    // What executes the roll-outs: the task's actual robot where its file describes one,
    // drawn from the run's seed as `pi2kcca run --seed S` draws it (RunSpec.robot_seed unset;
    // evaluators.default_evaluator), else the planning model.
    std::optional<pi2kcca::ActualRobot> robot;
    if (task.has_actual_robot()) robot.emplace(task, options.seed);
    // Where the search starts (starts.start_weights): the demonstration's DMP, or a warm start
    // computed on the planning model (the same call, with its default options, as Python's).
    const pi2kcca::WarmStart start = options.warm_start.value_or(task.warm_start());
    std::optional<pi2kcca::WarmStartResult> warm;
    if (start == pi2kcca::WarmStart::kModel) warm = pi2kcca::model_warm_start(task);
    if (start == pi2kcca::WarmStart::kKinematic) warm = pi2kcca::kinematic_warm_start(task);
    pi2kcca::Dmp dmp = task.dmp();
    if (warm) dmp.set_weights(warm->weights);
    pi2kcca::Optimizer optimizer(dmp, robot ? robot->cost() : task.cost(), config);

    std::printf("pi2kcca %s demo: %s (%s)\n", pi2kcca::kVersion, task.name().c_str(),
                task.description().c_str());
    std::printf("%s, %d iterations, seed %llu, lambda_init %g, %d joints, N = %d\n",
                options.algorithm.c_str(), iterations,
                static_cast<unsigned long long>(options.seed), config.exploration,
                task.n_joints(), task.grid().n_steps());
    if (warm)
      std::printf("from the %s warm start: J on the model %.6e -> %.6e (%s)\n",
                  warm->method.c_str(), warm->initial_cost, warm->cost, warm->status.c_str());
    if (robot)
      std::printf("every roll-out on the task's actual robot (its errors drawn from seed %llu; "
                  "docs/tasks.md): J, errors and success are the robot's\n",
                  static_cast<unsigned long long>(robot->seed()));
    const bool kcca = optimizer.outer_loop() != nullptr;
    // Line p: J after p updates, and (p >= 1) the best roll-out of update p and the mode the
    // next iteration explores in.
    const auto print_iteration = [&](int p, double cost) {
      if (p == 0) {
        std::printf("  iteration %4d  J = %.6e\n", 0, cost);
        return;
      }
      const pi2kcca::IterationRecord& record = optimizer.history()[p - 1];
      std::printf("  iteration %4d  J = %.6e  best roll-out %.4e%s%s\n", p, cost,
                  record.best_cost, kcca ? "  mode " : "",
                  kcca ? pi2kcca::to_string(record.mode).c_str() : "");
    };
    // The loop of runs.execute_run. Success: when the noise-free mean first meets the task's
    // tolerances.
    // On the actual robot, success is what its tool did (RobotEvaluator.success_tracker).
    pi2kcca::SuccessTracker success = [&] {
      if (robot) return pi2kcca::SuccessTracker(*robot, config.n_rollouts);
      return pi2kcca::SuccessTracker(task, config.n_rollouts);
    }();
    success.observe(0, optimizer.mean());
    for (int p = 1; p <= iterations; ++p) {
      optimizer.step();
      // The last update's mean is observed after conclude() (below), as in runs.run.
      if (p < iterations) success.observe(p, optimizer.mean());
      // Update p rolled out the mean after p - 1 updates beside its samples and recorded its
      // J: that completes line p - 1 without a roll-out of its own.
      print_iteration(p - 1, optimizer.history().back().noise_free_cost);
    }
    // J after the last update, told to the optimiser: an elitist one (the default
    // mean_acceptance) ends at its best evaluated mean if the last candidate is worse.
    const double cost = optimizer.conclude(optimizer.evaluate_mean());
    success.observe(iterations, optimizer.mean());
    print_iteration(iterations, cost);
    const double initial = optimizer.history().front().noise_free_cost;

    const pi2kcca::Trajectory learned = task.dmp().rollout(optimizer.mean(), task.grid());
    // The report of what executed the movement (RobotEvaluator.report: the robot's tool), and
    // on a robot what the planning model predicts beside it.
    const pi2kcca::TaskReport report = robot ? robot->evaluate(learned) : task.evaluate(learned);
    std::optional<pi2kcca::TipErrors> planned;
    if (robot) planned = task.tip_errors(learned);
    const auto model_says = [&](double mm) {
      if (!planned) return std::string();
      char text[64];
      std::snprintf(text, sizeof text, " on the robot (%.3f mm on the model)", mm);
      return std::string(text);
    };
    std::printf("final cost J = %.6e, decline rate %.1f%% ((J_0 - J_final) / J_0)\n", cost,
                100.0 * (initial - cost) / initial);
    for (std::size_t v = 0; v < task.via_points().size(); ++v)
      std::printf("via point %zu at %g s: Cartesian error %.3f mm%s\n", v + 1,
                  task.via_points()[v].time, report.via_errors_mm[v],
                  model_says(planned ? planned->via_mm[v] : 0.0).c_str());
    std::printf("end point: Cartesian error %.3f mm%s\n", report.end_error_mm,
                model_says(planned ? planned->end_mm : 0.0).c_str());
    const pi2kcca::Tolerances& tolerances = task.tolerances();
    std::printf("success (via <= %g mm, end <= %g mm): ", tolerances.via_mm, tolerances.end_mm);
    if (success.first_iteration())
      std::printf("first met at iteration %d, after %lld roll-outs; ", *success.first_iteration(),
                  *success.rollouts_to_success());
    else
      std::printf("never met; ");
    std::printf("%s at the end\n", report.within_tolerances ? "met" : "not met");
    const std::size_t violations =
        report.joint_limit_violations.size() + report.velocity_limit_violations.size();
    if (violations == 0) {
      std::printf("joint and velocity limits: respected\n");
    } else {
      for (const auto& v : report.joint_limit_violations)
        std::printf("limit violation: %s\n", v.describe().c_str());
      for (const auto& v : report.velocity_limit_violations)
        std::printf("limit violation: %s\n", v.describe().c_str());
    }
    if (options.output) {
      pi2kcca::demo::RunSettings settings;
      settings.seed = options.seed;
      settings.iterations = iterations;
      settings.exploration = options.exploration;
      settings.paper_update = options.paper_update;
      settings.start = start;
      settings.command = pi2kcca::demo::command_line("pi2kcca_demo", argc, argv);
      const auto record = pi2kcca::demo::run_record(task, settings, optimizer, success, cost,
                                                    report, robot ? &*robot : nullptr);
      if (record_only) {
        pi2kcca::demo::write_record(*options.output, record);
        std::printf("wrote the run record to %s\n", options.output->c_str());
      } else {
        std::string files;
        for (const std::string& name :
             pi2kcca::demo::write_run_folder(*options.output, task, record, optimizer.mean()))
          files += (files.empty() ? "" : ", ") + name;
        std::printf("wrote %s to %s/\n", files.c_str(), options.output->c_str());
      }
    }
    return 0;
  } catch (const std::invalid_argument& error) {
    // An unknown task or algorithm, a bad task file, or an output folder that cannot be
    // written: the user's to fix.
    std::fprintf(stderr, "pi2kcca_demo: %s\n", error.what());
    return 2;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "pi2kcca_demo: %s\n", error.what());
    return 1;
  }
}
