// pi2kcca_demo: the C++ core on its own, without Python. Runs one via-point task end to end:
// loads it (a preset embedded in the library, or a TOML task file), improves the
// demonstration's DMP with one of the four algorithms, prints the noise-free cost after every
// iteration, then the Cartesian via-point and end-point errors of the learned movement.
//
//   pi2kcca_demo [TASK] [--algorithm A] [--iterations N] [--seed S] [--exploration X]
//                [--output FILE]
//
// TASK is a preset name (scara-two-via by default) or a task file. Mistakes are one line on
// stderr and exit status 2. --output also writes the run as JSON, every number with 17
// significant digits (so it reads back bit for bit), with the keys of a run record of the
// Python package (learning_curve, history, final_weights, ...): the same task, algorithm and
// seed give the same numbers from `pi2kcca run` (tests/python/test_determinism.py).

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pi2kcca/common/files.hpp"
#include "pi2kcca/pi2kcca.hpp"
#include "pi2kcca/tasks/task.hpp"

namespace {

constexpr const char* kUsage =
    "usage: pi2kcca_demo [TASK] [--algorithm A] [--iterations N] [--seed S] [--exploration X]\n"
    "                    [--output FILE]\n"
    "  TASK           a preset (scara-one-via, scara-two-via, sawyer-one-via) or a task file\n"
    "                 (default: scara-two-via)\n"
    "  --algorithm    pi2, pi2_cma, pi2_kcca or pi2_cma_kcca (default: pi2_cma_kcca)\n"
    "  --iterations   updates (default: the task's, 80 for the presets)\n"
    "  --seed         the optimiser's seed (default: 0)\n"
    "  --exploration  lambda_init (default: the task's)\n"
    "  --output       also write the run as JSON to FILE (numbers exact to the last bit)\n";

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
  std::optional<std::string> output;
};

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
    } else if (arg == "--output") {
      options.output = value();
      if (options.output->empty()) throw UsageError("--output: expected a file name");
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

// --- JSON for --output: numbers with 17 significant digits, which round-trip exactly ------

std::string json_number(double x) {
  if (!std::isfinite(x)) return "null";  // JSON has no NaN; the Python records write null too
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", x);
  return text;
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char escape[8];
      std::snprintf(escape, sizeof escape, "\\u%04x", c);
      out += escape;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

template <typename T, typename Format>
std::string json_list(const std::vector<T>& values, Format format) {
  std::string out = "[";
  for (std::size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + format(values[i]);
  return out + "]";
}

std::string json_numbers(const std::vector<double>& values) {
  return json_list(values, json_number);
}

std::string run_json(const Options& options, const pi2kcca::Task& task,
                     const pi2kcca::OptimizerConfig& config, int iterations,
                     const pi2kcca::Optimizer& optimizer, double final_cost,
                     const pi2kcca::TaskReport& report) {
  const auto& history = optimizer.history();
  std::vector<double> noise_free, best, mean, decline;
  std::vector<std::string> modes, notes;
  std::vector<bool> fallback;
  std::vector<std::vector<double>> correlations;
  for (const pi2kcca::IterationRecord& r : history) {
    noise_free.push_back(r.noise_free_cost);
    best.push_back(r.best_cost);
    mean.push_back(r.mean_cost);
    decline.push_back(r.decline_rate);
    modes.push_back(pi2kcca::to_string(r.mode));
    notes.push_back(r.note);
    fallback.push_back(r.kcca_fallback);
    correlations.emplace_back(r.correlations.data(),
                              r.correlations.data() + r.correlations.size());
  }
  // The learning curve as the Python runner defines it: J of the mean each iteration sampled
  // around (J after p updates), then J after the last update.
  std::vector<double> curve = noise_free;
  curve.push_back(final_cost);
  std::vector<std::vector<double>> weights;
  for (int d = 0; d < optimizer.n_dofs(); ++d) {
    weights.emplace_back();
    for (int i = 0; i < optimizer.n_basis(); ++i) weights.back().push_back(optimizer.mean()(d, i));
  }
  const bool kcca = optimizer.outer_loop() != nullptr;
  std::string out = "{\n";
  const auto field = [&out](const char* key, const std::string& value, bool last = false) {
    out += std::string("  ") + json_string(key) + ": " + value + (last ? "\n" : ",\n");
  };
  field("format", json_string("pi2kcca.demo-run"));
  field("format_version", "1");
  field("pi2kcca_version", json_string(pi2kcca::kVersion));
  field("task", json_string(task.name()));
  field("algorithm", json_string(options.algorithm));
  field("seed", std::to_string(options.seed));
  field("iterations", std::to_string(iterations));
  field("exploration", json_number(config.exploration));
  field("initial_cost", json_number(curve.front()));
  field("final_cost", json_number(final_cost));
  field("learning_curve", json_numbers(curve));
  std::string h = "{\"noise_free_cost\": " + json_numbers(noise_free) +
                  ", \"best_cost\": " + json_numbers(best) + ", \"mean_cost\": " + json_numbers(mean);
  if (kcca)
    h += ", \"mode\": " + json_list(modes, json_string) +
         ", \"decline_rate\": " + json_numbers(decline) +
         ", \"correlations\": " + json_list(correlations, json_numbers) +
         ", \"kcca_fallback\": " +
         json_list(fallback, [](bool b) { return std::string(b ? "true" : "false"); }) +
         ", \"note\": " + json_list(notes, json_string);
  field("history", h + "}");
  field("final_weights", json_list(weights, json_numbers));
  field("via_errors_mm", json_numbers(report.via_errors_mm));
  field("end_error_mm", json_number(report.end_error_mm), true);
  return out + "}\n";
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
    const int iterations = options.iterations.value_or(task.iterations());
    pi2kcca::Optimizer optimizer(task.dmp(), task.cost(), config);

    std::printf("pi2kcca %s demo: %s (%s)\n", pi2kcca::kVersion, task.name().c_str(),
                task.description().c_str());
    std::printf("%s, %d iterations, seed %llu, lambda_init %g, %d joints, N = %d\n",
                options.algorithm.c_str(), iterations,
                static_cast<unsigned long long>(options.seed), config.exploration,
                task.n_joints(), task.grid().n_steps());
    const double initial = optimizer.evaluate_mean();
    std::printf("  iteration %4d  J = %.6e\n", 0, initial);
    double cost = initial;
    // Success: when the noise-free mean first meets the task's tolerances.
    pi2kcca::SuccessTracker success(task, config.n_rollouts);
    success.observe(0, optimizer.mean());
    for (int p = 1; p <= iterations; ++p) {
      optimizer.step();
      cost = optimizer.evaluate_mean();
      success.observe(p, optimizer.mean());
      const pi2kcca::IterationRecord& record = optimizer.history().back();
      const bool kcca = config.algorithm == pi2kcca::Algorithm::kPi2Kcca ||
                        config.algorithm == pi2kcca::Algorithm::kPi2CmaKcca;
      std::printf("  iteration %4d  J = %.6e  best roll-out %.4e%s%s\n", p, cost,
                  record.best_cost, kcca ? "  mode " : "",
                  kcca ? pi2kcca::to_string(record.mode).c_str() : "");
    }

    const pi2kcca::Trajectory learned = task.dmp().rollout(optimizer.mean(), task.grid());
    const pi2kcca::TaskReport report = task.evaluate(learned);
    std::printf("final cost J = %.6e, decline rate %.1f%% ((J_0 - J_final) / J_0)\n", cost,
                100.0 * (initial - cost) / initial);
    for (std::size_t v = 0; v < task.via_points().size(); ++v)
      std::printf("via point %zu at %g s: Cartesian error %.3f mm\n", v + 1,
                  task.via_points()[v].time, report.via_errors_mm[v]);
    std::printf("end point: Cartesian error %.3f mm\n", report.end_error_mm);
    const pi2kcca::Tolerances& tolerances = task.tolerances();
    std::printf("success (via <= %g mm, end <= %g mm): ", tolerances.via_mm, tolerances.end_mm);
    if (success.first_iteration())
      std::printf("first met at iteration %d, after %lld roll-outs; ", *success.first_iteration(),
                  *success.rollouts_to_success());
    else
      std::printf("never met; ");
    std::printf("%s at the end\n", report.within_tolerances ? "met" : "not met");
    if (options.output) {
      pi2kcca::write_file_atomically(
          *options.output,
          run_json(options, task, config, iterations, optimizer, cost, report));
      std::printf("wrote the run to %s\n", options.output->c_str());
    }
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
    return 0;
  } catch (const std::invalid_argument& error) {
    // An unknown task or algorithm, or a bad task file: the user's to fix.
    std::fprintf(stderr, "pi2kcca_demo: %s\n", error.what());
    return 2;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "pi2kcca_demo: %s\n", error.what());
    return 1;
  }
}
