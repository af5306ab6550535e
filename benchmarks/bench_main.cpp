// pi2kcca_bench: the C++ performance figures of the core. Run: build/cpp/benchmarks/pi2kcca_bench
// Each figure is the median over repeats of the mean time of a batch of calls, with the spread
// (the interquartile range over repeats). Pin to one core with `taskset -c 0` for the targets.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "pi2kcca/pi2kcca.hpp"

namespace {

struct Figure {
  double median_us, q1_us, q3_us;
};

Figure measure(const std::function<void()>& call, int calls_per_repeat = 200, int repeats = 31) {
  for (int i = 0; i < calls_per_repeat; ++i) call();  // warm up
  std::vector<double> times;
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < calls_per_repeat; ++i) call();
    const auto stop = std::chrono::steady_clock::now();
    times.push_back(std::chrono::duration<double, std::micro>(stop - start).count() /
                    calls_per_repeat);
  }
  std::sort(times.begin(), times.end());
  return {times[repeats / 2], times[repeats / 4], times[(3 * repeats) / 4]};
}

void report(const std::string& name, const Figure& f, double target_us = 0.0) {
  std::printf("%-52s %10.2f us  (IQR %.2f .. %.2f)", name.c_str(), f.median_us, f.q1_us, f.q3_us);
  if (target_us > 0.0)
    std::printf("  target <= %.0f us: %s", target_us, f.median_us <= target_us ? "met" : "MISSED");
  std::printf("\n");
}

void bench_rollout(int dofs, double target_us) {
  const pi2kcca::TimeGrid grid(5.0, 0.01);  // N = 501
  const Eigen::VectorXd y0 = Eigen::VectorXd::Zero(dofs);
  const Eigen::VectorXd goal = Eigen::VectorXd::LinSpaced(dofs, 0.5, 1.5);
  const pi2kcca::Dmp dmp(y0, goal, 5.0);
  const int K = 10;
  pi2kcca::DmpRollout roller(dmp, grid, K);
  const Eigen::MatrixXd weights = Eigen::MatrixXd::Random(dmp.n_basis(), K * dofs) * 20.0;
  report("DMP batched rollout K=10 D=" + std::to_string(dofs) + " M=10 N=501",
         measure([&] { roller.run(weights); }), target_us);
}

// The paper's SCARA two-via task in joint space: K = 10, D = 3, M = 10, N = 501.
struct ScaraTask {
  pi2kcca::TimeGrid grid{5.0, 0.01};
  pi2kcca::Dmp dmp;
  pi2kcca::ViaPointCost cost;
};

ScaraTask scara_task(double dt = 0.01) {
  const pi2kcca::TimeGrid grid(5.0, dt);
  Eigen::VectorXd start(3), goal(3), v1(3), v2(3);
  start << 0, 0, 0;
  goal << 0.7068, 1.1796, 0;
  v1 << 0.3299, 0.1777, 0;
  v2 << 0.4003, 0.8876, 0;
  return {grid, pi2kcca::fit_dmp(pi2kcca::minimum_jerk(start, goal, grid)),
          pi2kcca::ViaPointCost(grid, goal, {{1.8, v1}, {3.6, v2}})};
}

pi2kcca::OptimizerConfig step_config(pi2kcca::Algorithm algorithm, std::uint64_t seed = 0) {
  pi2kcca::OptimizerConfig config;
  config.algorithm = algorithm;
  config.exploration = 300.0;
  config.seed = seed;
  return config;
}

// Steps 51 to 1,600 of one run: the long-run regime, in which PI^2-CMA's eigenvalue bounds bind
// more often (about 3.3 eigendecompositions per step against about 1 in the first 80).
void bench_step(pi2kcca::Algorithm algorithm, double target_us) {
  const ScaraTask task = scara_task();
  pi2kcca::Optimizer optimizer(task.dmp, task.cost, step_config(algorithm));
  report("Optimizer::step " + pi2kcca::algorithm_name(algorithm) + " K=10 D=3 M=10 N=501",
         measure([&] { optimizer.step(); }, 50), target_us);
}

// The paper's protocol: whole 80-iteration runs (seeds 0-9), per step; each optimiser is made
// before its clock starts and destroyed after it stops.
void bench_paper_runs(pi2kcca::Algorithm algorithm, double target_us) {
  const ScaraTask task = scara_task();
  std::vector<double> times;
  for (int r = 0; r < 32; ++r) {
    double total_us = 0.0;
    for (std::uint64_t seed = 0; seed < 10; ++seed) {
      pi2kcca::Optimizer optimizer(task.dmp, task.cost, step_config(algorithm, seed));
      const auto start = std::chrono::steady_clock::now();
      for (int i = 0; i < 80; ++i) optimizer.step();
      total_us += std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() -
                                                            start).count();
    }
    if (r > 0) times.push_back(total_us / 800.0);  // the first repeat warms up
  }
  std::sort(times.begin(), times.end());
  const int n = static_cast<int>(times.size());
  report("  the same in 80-iteration runs (paper), per step",
         {times[n / 2], times[n / 4], times[(3 * n) / 4]}, target_us);
}

// Issue 13: a PI^2-CMA-KCCA step against a PI^2-CMA step in the paper's protocol (80-iteration
// runs, seeds 0-4, per step), at N = 501, 2001 and 8001 steps (the same 5 s movement sampled
// finer). The default outer loop fits at most 30 samples whatever N, so its ratio should stay
// flat; the paper's reading fits N / 25 time-indexed samples (measured up to N = 2001: at
// 8001 one of its runs takes minutes). Rounds interleave the variants, so that a noisy machine
// slows all alike; the median round is shown.
void bench_kcca_overhead(double target_ratio) {
  pi2kcca::OptimizerConfig paper = step_config(pi2kcca::Algorithm::kPi2CmaKcca);
  paper.kcca = pi2kcca::paper_reading();
  for (double dt : {0.01, 0.0025, 0.000625}) {
    const ScaraTask task = scara_task(dt);
    const int n_steps = task.cost.n_steps();
    struct Variant { const char* name; pi2kcca::OptimizerConfig config; std::vector<double> us; };
    std::vector<Variant> variants{
        {"pi2_cma", step_config(pi2kcca::Algorithm::kPi2Cma), {}},
        {"pi2_cma_kcca (gated default)", step_config(pi2kcca::Algorithm::kPi2CmaKcca), {}}};
    if (n_steps <= 2001) variants.push_back({"pi2_cma_kcca (paper's reading)", paper, {}});
    // At N = 501 a fit on 30 samples (about 1 ms) is most of the overhead: a shorter window
    // of recorded iterations makes the fits smaller (docs/algorithms.md, "The outer loop").
    if (n_steps <= 501)
      for (int window : {5, 3}) {
        pi2kcca::OptimizerConfig config = step_config(pi2kcca::Algorithm::kPi2CmaKcca);
        config.kcca.buffer_iterations = window;
        variants.push_back({window == 5 ? "pi2_cma_kcca (kcca_buffer_iterations 5)"
                                        : "pi2_cma_kcca (kcca_buffer_iterations 3)",
                            config, {}});
      }
    const int rounds = n_steps <= 501 ? 7 : 3;
    for (int r = 0; r < rounds; ++r)
      for (Variant& v : variants) {
        double total_us = 0.0;
        for (std::uint64_t seed = 0; seed < 5; ++seed) {
          pi2kcca::OptimizerConfig config = v.config;
          config.seed = seed;
          pi2kcca::Optimizer optimizer(task.dmp, task.cost, config);
          const auto start = std::chrono::steady_clock::now();
          for (int i = 0; i < 80; ++i) optimizer.step();
          total_us += std::chrono::duration<double, std::micro>(
                          std::chrono::steady_clock::now() - start).count();
        }
        v.us.push_back(total_us / 400.0);
      }
    std::vector<double> base = variants[0].us;
    std::sort(base.begin(), base.end());
    for (Variant& v : variants) {
      std::vector<double> ratios;
      for (int r = 0; r < rounds; ++r) ratios.push_back(v.us[r] / variants[0].us[r]);
      std::sort(ratios.begin(), ratios.end());
      std::sort(v.us.begin(), v.us.end());
      std::printf("80-iteration runs N=%-5d %-40s %10.1f us/step  x pi2_cma %.2f", n_steps, v.name,
                  v.us[rounds / 2], ratios[rounds / 2]);
      if (&v != &variants[0] && std::string(v.name).find("gated") != std::string::npos)
        std::printf("  target <= %.1f: %s", target_ratio,
                    ratios[rounds / 2] <= target_ratio ? "met" : "MISSED");
      std::printf("\n");
    }
  }
}

// Issue 28, item 2: a PI^2-CMA step against a PI^2 step on scara-two-via with its DMP fitted
// with M basis functions (K = 10, D = 3, N = 501, exploration 300), steps 21 to 240 of a run.
// At M = 100 PI^2-CMA's ceiling binds in most iterations after the first twenty. Batches
// interleave the two, so that a noisy machine slows both alike; the median ratio is shown.
void bench_wide_basis(double target_ratio) {
  const pi2kcca::Task scara = pi2kcca::load_task("scara-two-via");
  for (int m : {10, 100}) {
    pi2kcca::DmpConfig dmp_config;
    dmp_config.n_basis = m;
    const pi2kcca::Dmp wide = pi2kcca::fit_dmp(
        pi2kcca::minimum_jerk(scara.start_q(), scara.end_q(), scara.grid()), dmp_config);
    pi2kcca::Optimizer pi2(wide, scara.cost(), step_config(pi2kcca::Algorithm::kPi2));
    pi2kcca::Optimizer cma(wide, scara.cost(), step_config(pi2kcca::Algorithm::kPi2Cma));
    for (int i = 0; i < 20; ++i) pi2.step(), cma.step();
    std::vector<double> pi2_us, cma_us, ratios;
    for (int r = 0; r < 11; ++r) {
      for (auto* o : {&pi2, &cma}) {
        const auto start = std::chrono::steady_clock::now();
        for (int i = 0; i < 20; ++i) o->step();
        (o == &pi2 ? pi2_us : cma_us)
            .push_back(std::chrono::duration<double, std::micro>(
                           std::chrono::steady_clock::now() - start).count() / 20);
      }
      ratios.push_back(cma_us.back() / pi2_us.back());
    }
    const auto figure = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      const int n = static_cast<int>(v.size());
      return Figure{v[n / 2], v[n / 4], v[(3 * n) / 4]};
    };
    report("Optimizer::step pi2 scara-two-via M=" + std::to_string(m), figure(pi2_us));
    report("Optimizer::step pi2_cma scara-two-via M=" + std::to_string(m), figure(cma_us));
    const Figure ratio = figure(ratios);
    std::printf("%-52s %10.2fx  (IQR %.2f .. %.2f)", ("  pi2_cma / pi2 step, M=" +
                                                      std::to_string(m)).c_str(),
                ratio.median_us, ratio.q1_us, ratio.q3_us);
    if (m == 100)
      std::printf("  target <= %.1fx: %s", target_ratio,
                  ratio.median_us <= target_ratio ? "met" : "MISSED");
    std::printf("\n");
  }
}

// The task-space cost against Eq. (17) on the Sawyer presets: the same K = 10, D = 6, M = 10,
// N = 301, algorithm and exploration. PI^2 keeps its covariance, so that a step's work does not
// depend on where the run has got to (PI^2-CMA's eigenvalue bounds do), and the two are measured
// interleaved, batch by batch, so that a noisy machine slows both alike. The task-space step adds
// forward kinematics of the 11 roll-outs at the via and end steps; the cost alone is shown too.
void bench_task_space_overhead(double target_ratio) {
  const pi2kcca::Task joint_task = pi2kcca::load_task("sawyer-one-via");
  const pi2kcca::Task tool_task = pi2kcca::load_task("sawyer-one-via-task");
  pi2kcca::OptimizerConfig config;
  config.algorithm = pi2kcca::Algorithm::kPi2;
  config.exploration = 1000.0;
  pi2kcca::Optimizer joint(joint_task.dmp(), joint_task.cost(), config);
  pi2kcca::Optimizer tool(tool_task.dmp(), tool_task.cost(), config);
  pi2kcca::RowMatrixXd costs(joint.rollouts().batch_size(), joint.n_steps());
  for (int i = 0; i < 50; ++i) joint.step(), tool.step();  // warm up, and fill rollouts()
  const auto time = [](const std::function<void()>& call, int calls) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < calls; ++i) call();
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
               .count() / calls;
  };
  std::vector<double> joint_us, tool_us, ratios, joint_cost_us, tool_cost_us;
  for (int r = 0; r < 31; ++r) {
    joint_us.push_back(time([&] { joint.step(); }, 50));
    tool_us.push_back(time([&] { tool.step(); }, 50));
    ratios.push_back(tool_us.back() / joint_us.back());
    joint_cost_us.push_back(
        time([&] { joint_task.cost().evaluate(joint.rollouts(), costs); }, 200));
    tool_cost_us.push_back(time([&] { tool_task.cost().evaluate(tool.rollouts(), costs); }, 200));
  }
  const auto figure = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const int n = static_cast<int>(v.size());
    return Figure{v[n / 2], v[n / 4], v[(3 * n) / 4]};
  };
  report("Optimizer::step pi2 sawyer-one-via (D=6 N=301)", figure(joint_us));
  report("Optimizer::step pi2 sawyer-one-via-task", figure(tool_us));
  report("  cost of K+1 roll-outs, Eq. (17)", figure(joint_cost_us));
  report("  cost of K+1 roll-outs, task space (FK)", figure(tool_cost_us));
  const Figure ratio = figure(ratios);
  std::printf("%-52s %10.2fx  (IQR %.2f .. %.2f)  target <= %.1fx: %s\n",
              "  task-space / joint-space step", ratio.median_us, ratio.q1_us, ratio.q3_us,
              target_ratio, ratio.median_us <= target_ratio ? "met" : "MISSED");
}

// KCCA fit (Section 4.2) between n samples of joint 1 and joint d, M = 10 each: RBF kernel,
// default options (median-heuristic widths, r = 0.1, all components), y = tanh(x) + noise.
// O(n^3): three symmetric eigendecompositions of up to n x n and a few n x n x c products.
void bench_kcca_fit(int n) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  pi2kcca::RowMatrixXd x(n, 10), y(n, 10);
  for (int i = 0; i < n; ++i)
    for (int m = 0; m < 10; ++m) {
      x(i, m) = normal(rng);
      y(i, m) = std::tanh(x(i, m)) + 0.1 * normal(rng);
    }
  pi2kcca::Kcca kcca;
  report("Kcca::fit RBF n=" + std::to_string(n) + " M=10",
         measure([&] { kcca.fit(x, y); }, std::max(1, 500 / n)));
}

}  // namespace

int main() {
  std::printf("pi2kcca %s C++ benchmarks (median of 31 repeats)\n", pi2kcca::kVersion);
  bench_rollout(3, 50.0);
  bench_rollout(6, 0.0);
  bench_step(pi2kcca::Algorithm::kPi2, 100.0);
  bench_paper_runs(pi2kcca::Algorithm::kPi2, 100.0);
  bench_step(pi2kcca::Algorithm::kPi2Cma, 100.0);
  bench_paper_runs(pi2kcca::Algorithm::kPi2Cma, 100.0);
  bench_step(pi2kcca::Algorithm::kPi2Kcca, 0.0);
  bench_step(pi2kcca::Algorithm::kPi2CmaKcca, 0.0);
  bench_wide_basis(2.0);
  bench_task_space_overhead(1.3);
  bench_kcca_overhead(1.3);
  for (int n : {25, 50, 100, 500}) bench_kcca_fit(n);
  return 0;
}
