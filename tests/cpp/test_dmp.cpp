// Tests of the DMP module (Section 2, Eqs. (1)-(2)). Each compares against something
// independent: a closed form, the demonstration itself, or hand-made input.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "pi2kcca/pi2kcca.hpp"

using pi2kcca::Dmp;
using pi2kcca::DmpConfig;
using pi2kcca::DmpRollout;
using pi2kcca::TimeGrid;

namespace {

Eigen::VectorXd vec(std::initializer_list<double> values) {
  Eigen::VectorXd v(values.size());
  int i = 0;
  for (double x : values) v[i++] = x;
  return v;
}

std::string temp_path(const std::string& name) {
  return (std::string(::testing::TempDir()) + "/pi2kcca_" + name);
}

// The message of the std::invalid_argument that `call` throws, or "no error".
template <class Call>
std::string message(const Call& call) {
  try {
    call();
  } catch (const std::invalid_argument& error) {
    return std::string(error.what());
  }
  return std::string("no error");
}

}  // namespace

TEST(TimeGrid, CountsStepsAndRejectsOffGridValues) {
  const TimeGrid grid(5.0, 0.01);
  EXPECT_EQ(grid.n_steps(), 501);
  EXPECT_EQ(grid.index_of(1.8), 180);
  EXPECT_EQ(grid.index_of(3.6), 360);
  EXPECT_THROW(grid.index_of(1.805), std::invalid_argument);
  EXPECT_THROW(grid.index_of(5.1), std::invalid_argument);
  EXPECT_THROW(grid.index_of(-0.1), std::invalid_argument);
  EXPECT_THROW(TimeGrid(5.0, 0.0), std::invalid_argument);
  EXPECT_THROW(TimeGrid(5.0, -0.01), std::invalid_argument);
  EXPECT_THROW(TimeGrid(0.005, 0.01), std::invalid_argument);
  EXPECT_THROW(TimeGrid(5.005, 0.01), std::invalid_argument);
  EXPECT_THROW(TimeGrid(std::nan(""), 0.01), std::invalid_argument);
}

TEST(Dmp, CanonicalSystemMatchesClosedForm) {
  DmpConfig config;
  config.alpha_x = 3.0;
  const Dmp dmp(vec({0.0}), vec({1.0}), 2.0, config);
  for (double t : {0.0, 0.3, 1.0, 2.0, 3.7})
    EXPECT_NEAR(dmp.phase(t), std::exp(-3.0 * t / 2.0), 1e-15);
  // The basis centres are laid out equally in time: c_i = x(i tau / (M - 1)).
  for (int i = 0; i < dmp.n_basis(); ++i)
    EXPECT_NEAR(dmp.centres()[i], dmp.phase(2.0 * i / (dmp.n_basis() - 1)), 1e-15);
}

TEST(Dmp, ZeroWeightsGiveTheCriticallyDampedSpring) {
  // With no forcing term Eq. (1) is tau^2 ydd = a (a/4 (g - y) - tau yd), whose solution from
  // rest is y = g + (y0 - g)(1 + w t) exp(-w t) with w = a / (2 tau): no overshoot.
  const double tau = 1.5, alpha = 25.0, y0 = -0.4, g = 0.9;
  const Dmp dmp(vec({y0}), vec({g}), tau);
  const TimeGrid grid(3.0, 0.01);
  const pi2kcca::Trajectory out = dmp.rollout(grid);
  const double w = alpha / (2.0 * tau);
  double max_error = 0.0;
  for (int n = 0; n < grid.n_steps(); ++n) {
    const double t = grid.time(n);
    const double expected = g + (y0 - g) * (1 + w * t) * std::exp(-w * t);
    const double expected_v = (y0 - g) * (-w * w * t) * std::exp(-w * t);
    max_error = std::max(max_error, std::abs(out.positions(n, 0) - expected));
    EXPECT_NEAR(out.velocities(n, 0), expected_v, 1e-10);
    EXPECT_LE(out.positions(n, 0), g + 1e-12) << "overshoot at t = " << t;
    if (n > 0) EXPECT_GE(out.positions(n, 0), out.positions(n - 1, 0) - 1e-14);
    EXPECT_EQ(out.forcing(n, 0), 0.0);
  }
  // The discretisation is exact for an unforced linear system.
  EXPECT_LT(max_error, 1e-12);
  EXPECT_NEAR(out.positions(grid.n_steps() - 1, 0), g, 1e-6);
}

TEST(Dmp, FitReproducesMinimumJerkDemonstration) {
  const TimeGrid grid(5.0, 0.01);
  const pi2kcca::Demonstration demo =
      pi2kcca::minimum_jerk(vec({0.0, 0.0, 0.0}), vec({0.7068, 1.1796, 0.0}), grid);
  for (auto method : {pi2kcca::FitMethod::kLeastSquares, pi2kcca::FitMethod::kLocallyWeighted}) {
    const Dmp dmp = pi2kcca::fit_dmp(demo, DmpConfig{}, method);
    const pi2kcca::Trajectory out = dmp.rollout(grid);
    for (int d = 0; d < 2; ++d) {
      const double range = std::abs(demo.positions(grid.n_steps() - 1, d));
      const double rms =
          std::sqrt((out.positions.col(d) - demo.positions.col(d)).squaredNorm() / grid.n_steps());
      // Bound: RMS error below 0.3% (least squares) and 1.5% (LWR) of the joint's range with
      // M = 10 basis functions.
      const double bound = method == pi2kcca::FitMethod::kLeastSquares ? 0.003 : 0.015;
      EXPECT_LT(rms, bound * range) << "joint " << d;
      EXPECT_NEAR(out.positions(0, d), demo.positions(0, d), 1e-15);
    }
    // The still joint (goal == start, the paper's q3) gets no forcing term and stays put.
    EXPECT_EQ(dmp.weights().row(2).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ(out.positions.col(2).cwiseAbs().maxCoeff(), 0.0);
  }
  // More basis functions fit more closely: M = 30 gives 0.05% of the range.
  DmpConfig fine;
  fine.n_basis = 30;
  const pi2kcca::Trajectory out = pi2kcca::fit_dmp(demo, fine).rollout(grid);
  const double rms =
      std::sqrt((out.positions.col(1) - demo.positions.col(1)).squaredNorm() / grid.n_steps());
  EXPECT_LT(rms, 5e-4 * 1.1796);
}

// K = 4 integrates all N steps in one span; K = 37 (111 columns: a partial block of 3) and
// K = 250 in spans of 73 and 16 steps (dmp.cpp), whose state must carry over exactly.
TEST(Dmp, BatchedRolloutMatchesSingleRolloutsAndAllocatesNothing) {
  const TimeGrid grid(5.0, 0.01);
  const Dmp dmp(vec({0.1, -0.2, 0.3}), vec({0.7, 1.2, 0.3}), 5.0);
  const int D = 3, M = dmp.n_basis();
  for (const int K : {4, 37, 250}) {
    SCOPED_TRACE("K = " + std::to_string(K));
    Eigen::MatrixXd weights = Eigen::MatrixXd::Random(M, K * D) * 50.0;
    DmpRollout roller(dmp, grid, K);
    Eigen::internal::set_is_malloc_allowed(false);
    roller.run(weights);
    roller.run(weights);
    Eigen::internal::set_is_malloc_allowed(true);
    double worst = 0.0;
    for (int k = 0; k < K; ++k) {
      const Eigen::MatrixXd w = weights.middleCols(k * D, D).transpose();  // D x M
      const pi2kcca::Trajectory single = dmp.rollout(w, grid);
      for (int d = 0; d < D; ++d) {
        const int c = k * D + d;
        worst = std::max({worst, (roller.positions().col(c) - single.positions.col(d)).norm(),
                          (roller.velocities().col(c) - single.velocities.col(d)).norm(),
                          (roller.accelerations().col(c) - single.accelerations.col(d)).norm(),
                          (roller.forcing().col(c) - single.forcing.col(d)).norm()});
      }
    }
    EXPECT_EQ(worst, 0.0);
    EXPECT_THROW(roller.run(Eigen::MatrixXd::Zero(M, K * D + 1)), std::invalid_argument);
  }
}

// Weights that change every step but are the same at every step give run()'s movement exactly,
// in one span (K = 2) and in spans (K = 60).
TEST(Dmp, TimeVaryingRolloutOfConstantWeightsMatchesRun) {
  const TimeGrid grid(2.0, 0.01);
  const Dmp dmp(vec({0.1, -0.2, 0.3}), vec({0.7, 1.2, 0.3}), 2.0);
  const int D = 3, M = dmp.n_basis(), N = grid.n_steps();
  for (const int K : {2, 60}) {
    SCOPED_TRACE("K = " + std::to_string(K));
    const Eigen::MatrixXd weights = Eigen::MatrixXd::Random(M, K * D) * 50.0;
    Eigen::MatrixXd varying(M, K * N * D);
    for (int k = 0; k < K; ++k)
      for (int n = 0; n < N; ++n) varying.middleCols((k * N + n) * D, D) = weights.middleCols(k * D, D);
    DmpRollout constant(dmp, grid, K), per_step(dmp, grid, K);
    constant.run(weights);
    per_step.run_time_varying(varying);
    // The forcing is formed as a dot product per step there and as a sum in the hot loop here,
    // so the two may differ in the last bits; the integration of equal forcing may not.
    EXPECT_LT((per_step.forcing() - constant.forcing()).cwiseAbs().maxCoeff(),
              1e-12 * constant.forcing().cwiseAbs().maxCoeff());
    EXPECT_LT((per_step.positions() - constant.positions()).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Dmp, RolloutSatisfiesEquationOneAtEveryStep) {
  const TimeGrid grid(2.0, 0.002);
  Dmp dmp(vec({0.2, 1.0}), vec({-0.5, 2.0}), 2.0);
  Eigen::MatrixXd w = Eigen::MatrixXd::Random(2, dmp.n_basis()) * 30.0;
  dmp.set_weights(w);
  const pi2kcca::Trajectory out = dmp.rollout(grid);
  for (int n = 0; n < grid.n_steps(); n += 7) {
    const double x = dmp.phase(grid.time(n));
    const Eigen::VectorXd psi = dmp.normalised_basis(x);
    for (int d = 0; d < 2; ++d) {
      const double f = psi.dot(w.row(d).transpose()) * x * (dmp.goal()[d] - dmp.y0()[d]);
      const double tau2 = dmp.tau() * dmp.tau();
      EXPECT_NEAR(out.forcing(n, d), f / tau2, 1e-12);
      const double spring = dmp.alpha_y() * (dmp.beta_y() * (dmp.goal()[d] - out.positions(n, d)) -
                                             dmp.tau() * out.velocities(n, d));
      EXPECT_NEAR(out.accelerations(n, d), (spring + f) / tau2, 1e-10);
    }
  }
  // Integrating the accelerations reproduces the velocities (trapezoid rule, O(dt^2)).
  for (int n = 1; n < grid.n_steps(); ++n)
    EXPECT_NEAR(out.velocities(n, 0) - out.velocities(n - 1, 0),
                0.5 * grid.dt() * (out.accelerations(n, 0) + out.accelerations(n - 1, 0)), 1e-3);
}

TEST(Dmp, JsonRoundTripKeepsEveryParameter) {
  const TimeGrid grid(5.0, 0.01);
  const Dmp dmp = pi2kcca::fit_dmp(
      pi2kcca::minimum_jerk(vec({0.0, 0.5}), vec({0.7068, 1.1796}), grid));
  const std::string path = temp_path("dmp.json");
  pi2kcca::save_dmp(dmp, path, {"q1", "q2"});
  std::vector<std::string> names;
  const Dmp back = pi2kcca::load_dmp(path, &names);
  EXPECT_EQ(names, (std::vector<std::string>{"q1", "q2"}));
  EXPECT_EQ((back.weights() - dmp.weights()).norm(), 0.0);
  EXPECT_EQ((back.centres() - dmp.centres()).norm(), 0.0);
  EXPECT_EQ((back.widths() - dmp.widths()).norm(), 0.0);
  EXPECT_EQ(back.tau(), dmp.tau());
  EXPECT_EQ(back.alpha_x(), dmp.alpha_x());
  EXPECT_EQ(back.beta_y(), dmp.beta_y());
  EXPECT_EQ((back.rollout(grid).positions - dmp.rollout(grid).positions).norm(), 0.0);
  std::remove(path.c_str());
  EXPECT_THROW(pi2kcca::dmp_from_json("{\"format\": \"pi2kcca.dmp\"}"), std::invalid_argument);
  EXPECT_THROW(pi2kcca::dmp_from_json("not json"), std::invalid_argument);
}

TEST(Demonstration, CsvRoundTripsThroughTheFit) {
  // Write a minimum-jerk movement sampled at 250 Hz, read it back at dt = 0.01.
  const TimeGrid fine(2.0, 0.004);
  const pi2kcca::Demonstration truth =
      pi2kcca::minimum_jerk(vec({0.1, -0.3}), vec({0.8, 0.4}), fine);
  const std::string path = temp_path("demo.csv");
  {
    std::ofstream out(path);
    out.precision(17);
    out << "time,shoulder,elbow\n";
    for (int n = 0; n < fine.n_steps(); ++n)
      out << fine.time(n) + 10.0 << "," << truth.positions(n, 0) << "," << truth.positions(n, 1)
          << "\n";
  }
  const pi2kcca::Demonstration demo = pi2kcca::load_demonstration_csv(path, 0.01);
  EXPECT_EQ(demo.n_steps(), 201);
  EXPECT_EQ(demo.joint_names, (std::vector<std::string>{"shoulder", "elbow"}));
  const pi2kcca::Demonstration expected =
      pi2kcca::minimum_jerk(vec({0.1, -0.3}), vec({0.8, 0.4}), TimeGrid(2.0, 0.01));
  EXPECT_LT((demo.positions - expected.positions).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((demo.velocities - expected.velocities).cwiseAbs().maxCoeff(), 1e-4);
  const Dmp dmp = pi2kcca::fit_dmp(demo);
  const pi2kcca::Trajectory out = dmp.rollout(demo.grid);
  EXPECT_LT((out.positions - expected.positions).cwiseAbs().maxCoeff(), 0.01 * 0.7);
  std::remove(path.c_str());
}

TEST(Demonstration, BadCsvInputNamesTheProblem) {
  const std::string path = temp_path("bad.csv");
  auto write = [&](const std::string& text) { std::ofstream(path) << text; };
  auto message = [&](double dt) {
    try {
      pi2kcca::load_demonstration_csv(path, dt);
    } catch (const std::invalid_argument& error) {
      return std::string(error.what());
    }
    return std::string("no error");
  };
  write("t,q\n0,0\n0.1,1\n0.1,2\n");
  EXPECT_NE(message(0.01).find("strictly increasing"), std::string::npos);
  write("t,q1,q2\n0,0,1\n0.1,1\n");
  EXPECT_NE(message(0.01).find("expected 3 columns"), std::string::npos);
  write("t\n0\n0.1\n");
  EXPECT_NE(message(0.01).find("at least one joint column"), std::string::npos);
  write("t,q\n0,0\n0.1,abc\n");
  EXPECT_NE(message(0.01).find("not a number"), std::string::npos);
  write("t,q\n0,0\n0.1,nan\n");
  EXPECT_NE(message(0.01).find("finite"), std::string::npos);
  write("t,q\n0,0\n0.1,1\n");
  EXPECT_NE(message(0.0).find("dt must be > 0"), std::string::npos);
  EXPECT_NE(message(1.0).find("shorter than dt"), std::string::npos);
  std::remove(path.c_str());
  EXPECT_NE(message(0.01).find("cannot open"), std::string::npos);
}

TEST(Dmp, BadParametersAreRejected) {
  DmpConfig config;
  config.n_basis = 1;
  EXPECT_THROW(Dmp(vec({0.0}), vec({1.0}), 1.0, config), std::invalid_argument);
  EXPECT_THROW(Dmp(vec({0.0}), vec({1.0, 2.0}), 1.0), std::invalid_argument);
  EXPECT_THROW(Dmp(vec({0.0}), vec({1.0}), 0.0), std::invalid_argument);
  EXPECT_THROW(Dmp(vec({std::nan("")}), vec({1.0}), 1.0), std::invalid_argument);
  Dmp dmp(vec({0.0}), vec({1.0}), 1.0);
  EXPECT_THROW(dmp.set_weights(Eigen::MatrixXd::Zero(2, 10)), std::invalid_argument);
  Eigen::MatrixXd inf = Eigen::MatrixXd::Zero(1, 10);
  inf(0, 3) = INFINITY;
  EXPECT_THROW(dmp.set_weights(inf), std::invalid_argument);
}

// Finite input whose arithmetic overflows is refused with a message, never rolled out to inf.
TEST(Dmp, FiniteInputThatOverflowsIsRefused) {
  EXPECT_NE(message([] { Dmp(vec({1e308}), vec({-1e308}), 1.0); }).find("goal - y0 of joint 0"),
            std::string::npos);
  EXPECT_NE(message([] { Dmp(vec({0.0}), vec({1.0}), 1e-160); }).find("1 / tau^2 overflows"),
            std::string::npos);
  const TimeGrid grid(1.0, 0.01);
  const Dmp dmp(vec({0.0}), vec({1e3}), 1.0);  // a_f = (g - y0) psi w / tau^2 up to 1e311
  EXPECT_NE(message([&] { dmp.rollout(Eigen::MatrixXd::Constant(1, 10, 1e308), grid); })
                .find("the roll-out overflows a double"),
            std::string::npos);
  EXPECT_TRUE(dmp.rollout(Eigen::MatrixXd::Constant(1, 10, 1e6), grid).positions.allFinite());
  EXPECT_NE(message([&] { pi2kcca::minimum_jerk(vec({1e308}), vec({-1e308}), grid); })
                .find("the minimum-jerk demonstration overflows a double"),
            std::string::npos);
  Eigen::VectorXd times(2);
  times << 0.0, 0.1;
  pi2kcca::RowMatrixXd huge(2, 1);
  huge << 1.8e307, 0.0;
  EXPECT_NE(message([&] { pi2kcca::resample_demonstration(times, huge, 0.01); })
                .find("the resampled demonstration overflows a double"),
            std::string::npos);
}

// K D overflowed an int for K near 1e9 (a segfault); sizes that cannot be allocated are refused
// with the size in the message, before anything is allocated.
TEST(DmpRollout, HugeBatchesAreRefusedBeforeAllocating) {
  const pi2kcca::TimeGrid grid(5.0, 0.01);
  const pi2kcca::Dmp dmp(Eigen::VectorXd::Zero(3), Eigen::VectorXd::Ones(3), 5.0);
  for (int k : {10000000, 750000000, 1000000000}) {
    try {
      pi2kcca::DmpRollout roller(dmp, grid, k);
      ADD_FAILURE() << k;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("a DmpRollout of batch_size " + std::to_string(k) +
                                           " (K) x 3 joints x 501 steps needs"),
                std::string::npos)
          << e.what();
    }
  }
  EXPECT_LE(pi2kcca::max_workspace_bytes(), 16.0 * 1024 * 1024 * 1024);
  EXPECT_EQ(pi2kcca::DmpRollout(dmp, grid, 100).batch_size(), 100);
}

// Before any run the buffers hold zeros, which read like a movement standing at the goal
// (issue 27: DmpRollout(...).positions returned them): reading them then is an error, and after
// a run (of either kind) it is not.
TEST(DmpRollout, ReadingTheBuffersBeforeAnyRunIsAnError) {
  const pi2kcca::TimeGrid grid(1.0, 0.01);
  const pi2kcca::Dmp dmp(vec({0.1, -0.2}), vec({0.7, 1.2}), 1.0);
  pi2kcca::DmpRollout roller(dmp, grid, 2);
  EXPECT_FALSE(roller.has_run());
  for (const auto& [name, read] :
       std::vector<std::pair<std::string, std::function<void()>>>{
           {"positions", [&] { roller.positions(); }},
           {"velocities", [&] { roller.velocities(); }},
           {"accelerations", [&] { roller.accelerations(); }},
           {"forcing", [&] { roller.forcing(); }}}) {
    try {
      read();
      ADD_FAILURE() << name;
    } catch (const std::logic_error& e) {
      EXPECT_EQ(std::string(e.what()), "DmpRollout." + name +
                                           " before any roll-out: call run(weights) (or "
                                           "run_time_varying) first; until then the buffers "
                                           "hold only zeros");
    }
  }
  // A refused run is no run.
  EXPECT_THROW(roller.run(Eigen::MatrixXd::Zero(dmp.n_basis(), 5)), std::invalid_argument);
  EXPECT_FALSE(roller.has_run());
  roller.run(Eigen::MatrixXd::Zero(dmp.n_basis(), 4));
  EXPECT_TRUE(roller.has_run());
  EXPECT_DOUBLE_EQ(roller.positions()(0, 0), 0.1);  // the start, y0
  pi2kcca::DmpRollout varying(dmp, grid, 1);
  varying.run_time_varying(Eigen::MatrixXd::Zero(dmp.n_basis(), 2 * grid.n_steps()));
  EXPECT_DOUBLE_EQ(varying.positions()(0, 1), -0.2);
}

// Bad input found by tests/python/bad_inputs (issue 16's census): each is refused with a message
// that names the value and what was expected, and none crashes or allocates without bound.
TEST(Dmp, CensusDefectsAreRefusedWithTheirNames) {
  const auto has = [](const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
  };
  // Nested arrays: nlohmann::json's dump() recursed once per level into the message (SIGSEGV
  // at 100,000 levels; 40,044 characters at 20,000).
  for (const int depth : {65, 20000, 100000}) {
    const std::string text =
        "{\"format\": " + std::string(depth, '[') + std::string(depth, ']') + "}";
    const std::string m = message([&] { pi2kcca::dmp_from_json(text); });
    EXPECT_TRUE(has(m, "more than 64 levels deep")) << m;
    EXPECT_LT(m.size(), 200u) << m;
  }
  const std::string m = message([] { pi2kcca::dmp_from_json("{\"format\": [[[1, 2, 3]]]}"); });
  EXPECT_TRUE(has(m, "format must be")) << m;
  // Values written into messages are cut at 80 characters.
  const std::string long_format =
      message([] { pi2kcca::dmp_from_json("{\"format\": \"" + std::string(1000, 'x') + "\"}"); });
  EXPECT_TRUE(has(long_format, "...")) << long_format;
  EXPECT_LT(long_format.size(), 200u) << long_format;

  // n_basis that disagrees with the arrays was ignored.
  const Dmp dmp(vec({0.0, 0.0}), vec({1.0, 1.0}), 1.0);
  std::string text = pi2kcca::dmp_to_json(dmp);
  text.replace(text.find("\"n_basis\": 10"), 13, "\"n_basis\": 1099511627776");
  EXPECT_TRUE(has(message([&] { pi2kcca::dmp_from_json(text); }),
                  "n_basis is 1099511627776, but the arrays hold 10 basis functions"));
  // A directory read as an empty file.
  EXPECT_TRUE(has(message([] { pi2kcca::load_dmp(::testing::TempDir()); }), "is a directory"));

  // Sizes are checked before allocating (std::bad_alloc before).
  DmpConfig huge;
  huge.n_basis = 2147483647;
  EXPECT_TRUE(has(message([&] { Dmp(vec({0.0, 0.0}), vec({1.0, 1.0}), 1.0, huge); }),
                  "a Dmp of n_basis 2147483647 (M) x 2 joints needs"));

  // Gains that made every roll-out inf or NaN, or every basis width 0.
  const auto with = [&](double alpha_y, std::optional<double> beta_y, double alpha_x) {
    DmpConfig config;
    config.alpha_y = alpha_y;
    config.beta_y = beta_y;
    config.alpha_x = alpha_x;
    return message([&] { Dmp(vec({0.0}), vec({1.0}), 1.0, config); });
  };
  EXPECT_TRUE(has(with(1e100, std::nullopt, 4.6), "alpha_y must be in (0, 1e+06], got 1e+100"));
  EXPECT_TRUE(has(with(25.0, 1e300, 4.6), "beta_y must be in (0, 1e+06], got 1e+300"));
  EXPECT_TRUE(has(with(25.0, std::nullopt, 1e300), "alpha_x must be in (0, 100], got 1e+300"));
  EXPECT_TRUE(has(with(25.0, std::nullopt, std::nan("")), "alpha_x must be in (0, 100]"));
  // The bounds themselves roll out finitely on the presets' grid (dt = 0.01 s).
  const TimeGrid grid(1.0, 0.01);
  for (const auto& [alpha_y, beta_y, alpha_x] :
       {std::tuple{1e6, 1e6, 100.0}, std::tuple{25.0, 6.25, 100.0}, std::tuple{1e6, 1e-6, 1.0}}) {
    DmpConfig config;
    config.alpha_y = alpha_y;
    config.beta_y = beta_y;
    config.alpha_x = alpha_x;
    const Dmp edge(vec({0.0}), vec({1.0}), 1.0, config);
    EXPECT_NO_THROW(edge.rollout(Eigen::MatrixXd::Constant(1, 10, 1.0), grid))
        << alpha_y << " " << beta_y << " " << alpha_x;
  }
}
