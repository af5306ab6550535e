// Kinematics from several C++ threads at once. KDL's Joint::pose() keeps a cache of its last
// answer inside the joint (mutable members written by a const method), so two threads that run
// forward kinematics on one KDL::Chain race and can read each other's half-written rotation.
// Each KinematicsSolver therefore owns a private copy of the chain; these tests give every
// thread a solver of its own on ONE shared KinematicChain (as copies of a chain share its KDL
// description) and compare every answer, bit for bit, with the same answer computed alone.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <atomic>
#include <cstddef>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "pi2kcca/pi2kcca.hpp"

using pi2kcca::IkOptions;
using pi2kcca::IkResult;
using pi2kcca::IkTarget;
using pi2kcca::KinematicChain;
using pi2kcca::KinematicsSolver;
using pi2kcca::RobotModel;
using pi2kcca::RowMatrixXd;
using pi2kcca::Task;

namespace {

// More threads than the two cores of a small CI machine, so that preemption interleaves them
// as well as parallel execution does.
constexpr int kThreads = 4;
// Configurations per thread and passes over them: with the old shared chain a few thousand FK
// calls per thread were enough to see wrong poses on every run.
constexpr int kConfigurations = 32;
constexpr int kPasses = 200;

// Configurations inside the limits, different in every thread (the cache is only overwritten
// when the angle differs from the last one seen).
std::vector<Eigen::VectorXd> configurations(const KinematicChain& chain, std::uint64_t seed) {
  std::mt19937_64 random(seed);
  std::vector<Eigen::VectorXd> out;
  for (int c = 0; c < kConfigurations; ++c) {
    Eigen::VectorXd q(chain.n_joints());
    for (int j = 0; j < chain.n_joints(); ++j)
      q[j] = std::uniform_real_distribution<double>(chain.lower_limits()[j],
                                                    chain.upper_limits()[j])(random);
    out.push_back(q);
  }
  return out;
}

// Runs work(t) in kThreads threads at once, released together so that they overlap.
template <typename Work>
void in_threads(Work work) {
  std::atomic<int> ready{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      ++ready;
      while (ready.load() < kThreads) std::this_thread::yield();
      work(t);
    });
  for (std::thread& thread : threads) thread.join();
}

}  // namespace

TEST(KinematicsThreads, SolversOnOneSharedChainGiveTheSequentialPosesAndJacobians) {
  const RobotModel robot = RobotModel::builtin("sawyer");
  const KinematicChain chain(robot, "base", "right_hand");

  std::vector<std::vector<Eigen::VectorXd>> q(kThreads);
  std::vector<std::vector<Eigen::Matrix4d>> poses(kThreads);
  std::vector<std::vector<Eigen::MatrixXd>> jacobians(kThreads);
  KinematicsSolver alone(chain);
  for (int t = 0; t < kThreads; ++t) {
    q[t] = configurations(chain, 100 + t);
    for (const Eigen::VectorXd& qc : q[t]) {
      poses[t].push_back(alone.forward_kinematics(qc));
      jacobians[t].push_back(alone.jacobian(qc));
    }
  }

  std::vector<long> wrong_poses(kThreads, 0), wrong_jacobians(kThreads, 0);
  in_threads([&](int t) {
    const KinematicChain copy = chain;  // shares the KDL description with `chain`
    KinematicsSolver solver(copy);
    for (int pass = 0; pass < kPasses; ++pass)
      for (std::size_t c = 0; c < q[t].size(); ++c) {
        if (solver.forward_kinematics(q[t][c]) != poses[t][c]) ++wrong_poses[t];
        if (solver.jacobian(q[t][c]) != jacobians[t][c]) ++wrong_jacobians[t];
      }
  });
  for (int t = 0; t < kThreads; ++t) {
    EXPECT_EQ(wrong_poses[t], 0) << "thread " << t << ": wrong poses of "
                                 << kPasses * kConfigurations;
    EXPECT_EQ(wrong_jacobians[t], 0) << "thread " << t << ": wrong Jacobians of "
                                     << kPasses * kConfigurations;
  }
}

TEST(KinematicsThreads, CopiedAndMovedSolversGiveTheSequentialPoses) {
  // Copies and moves rebuild or keep the KDL solvers on a chain of their own: a copy made in
  // one thread and used in another, or a moved-from solver's chain, must not be shared.
  const RobotModel robot = RobotModel::builtin("sawyer");
  const KinematicChain chain(robot, "base", "right_hand");
  KinematicsSolver prototype(chain);
  std::vector<std::vector<Eigen::VectorXd>> q(kThreads);
  std::vector<std::vector<Eigen::Matrix4d>> poses(kThreads);
  for (int t = 0; t < kThreads; ++t) {
    q[t] = configurations(chain, 200 + t);
    for (const Eigen::VectorXd& qc : q[t]) poses[t].push_back(prototype.forward_kinematics(qc));
  }
  std::vector<KinematicsSolver> solvers;
  for (int t = 0; t < kThreads; ++t) solvers.push_back(prototype);  // copies, then moves
  KinematicsSolver assigned(KinematicChain(robot, "base", "right_l4"));
  assigned = prototype;
  solvers.back() = std::move(assigned);

  std::vector<long> wrong(kThreads, 0);
  in_threads([&](int t) {
    for (int pass = 0; pass < kPasses; ++pass)
      for (std::size_t c = 0; c < q[t].size(); ++c)
        if (solvers[t].forward_kinematics(q[t][c]) != poses[t][c]) ++wrong[t];
  });
  for (int t = 0; t < kThreads; ++t)
    EXPECT_EQ(wrong[t], 0) << "thread " << t << ": wrong poses of " << kPasses * kConfigurations;
}

TEST(KinematicsThreads, InverseKinematicsAndTasksInThreadsGiveTheSequentialAnswers) {
  // solve_ik runs KDL's LMA solver, FK and Jacobian, and a Task's end_effector_path and
  // evaluate make a solver per call: all on the chain one Task (or KinematicChain) shares.
  const Task task = Task::from_toml(pi2kcca::preset_toml("sawyer-one-via"));
  const RowMatrixXd path = task.demonstration().positions;
  const RowMatrixXd expected_path = task.end_effector_path(path);
  const pi2kcca::Trajectory rollout = task.dmp().rollout(task.grid());
  const double expected_end_error = task.evaluate(rollout).end_error_mm;
  IkOptions options;
  options.n_seeds = 4;
  std::vector<IkTarget> targets;
  std::vector<IkResult> expected;
  KinematicsSolver alone(task.chain());
  for (int t = 0; t < kThreads; ++t) {
    targets.push_back({task.end_position() + Eigen::Vector3d(0.01 * t, -0.01 * t, 0.005 * t),
                       std::nullopt});
    expected.push_back(alone.solve_ik(targets[t], task.start_q(), options));
  }

  std::vector<int> wrong_ik(kThreads, 0), wrong_paths(kThreads, 0), wrong_reports(kThreads, 0);
  in_threads([&](int t) {
    KinematicsSolver solver(task.chain());
    for (int round = 0; round < 5; ++round) {
      const IkResult result = solver.solve_ik(targets[t], task.start_q(), options);
      if (result.q != expected[t].q || result.position_error != expected[t].position_error)
        ++wrong_ik[t];
      if (task.end_effector_path(path) != expected_path) ++wrong_paths[t];
      if (task.evaluate(rollout).end_error_mm != expected_end_error)
        ++wrong_reports[t];
    }
  });
  for (int t = 0; t < kThreads; ++t) {
    EXPECT_EQ(wrong_ik[t], 0) << "thread " << t << ": wrong IK answers of 5";
    EXPECT_EQ(wrong_paths[t], 0) << "thread " << t << ": wrong end-effector paths of 5";
    EXPECT_EQ(wrong_reports[t], 0) << "thread " << t << ": wrong reports of 5";
  }
}

// One task-space cost (and so one kinematics workspace) evaluated by several threads at once:
// its calls take turns on the workspace, so every thread's costs equal those computed alone.
TEST(KinematicsThreads, OneTaskSpaceCostSharedByThreads) {
  const Task task = pi2kcca::load_task("sawyer-one-via-task");
  const pi2kcca::Cost& cost = task.cost();
  std::vector<pi2kcca::Trajectory> movements;
  std::vector<Eigen::VectorXd> alone;
  std::mt19937_64 random(3);
  std::normal_distribution<double> normal(0.0, 40.0);
  for (int t = 0; t < kThreads; ++t) {
    Eigen::MatrixXd w = task.dmp().weights();
    for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] += normal(random);
    movements.push_back(task.dmp().rollout(w, task.grid()));
    alone.push_back(cost.evaluate(movements.back()));
  }
  std::vector<int> wrong(kThreads, 0);
  in_threads([&](int t) {
    for (int pass = 0; pass < 100; ++pass)
      if (cost.evaluate(movements[t]) != alone[t]) ++wrong[t];
  });
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(wrong[t], 0) << "thread " << t;
}
