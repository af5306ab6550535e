#include "pi2kcca/dmp/demonstration.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <utility>

namespace pi2kcca {

namespace {

// Finite input can still overflow: positions near 1e308 (or start and goal of opposite signs
// near it), or samples so close in time that the spline's slopes exceed a double.
void require_finite_demonstration(const Demonstration& demo, const char* what) {
  const std::pair<const RowMatrixXd*, const char*> parts[] = {
      {&demo.positions, "position"}, {&demo.velocities, "velocity"},
      {&demo.accelerations, "acceleration"}};
  for (const auto& [part, name] : parts)
    for (Eigen::Index n = 0; n < part->rows(); ++n)
      for (Eigen::Index d = 0; d < part->cols(); ++d)
        if (!std::isfinite((*part)(n, d)))
          fail(what, " overflows a double: its ", name, " of joint ", d, " at t = ",
               demo.grid.time(static_cast<int>(n)), " s is ", (*part)(n, d),
               "; scale the positions down or space the samples further apart");
}

}  // namespace

Demonstration minimum_jerk(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                           const TimeGrid& grid) {
  require(start.size() >= 1, "start must have at least one joint");
  require_size(goal, start.size(), "goal");
  require_finite(start, "start");
  require_finite(goal, "goal");
  const int steps = grid.n_steps();
  const int dofs = static_cast<int>(start.size());
  const double duration = grid.duration();
  Demonstration demo{grid, RowMatrixXd(steps, dofs), RowMatrixXd(steps, dofs),
                     RowMatrixXd(steps, dofs), {}};
  const Eigen::RowVectorXd delta = (goal - start).transpose();
  for (int n = 0; n < steps; ++n) {
    const double s = grid.time(n) / duration;
    const double s2 = s * s, s3 = s2 * s;
    const double p = 10 * s3 - 15 * s3 * s + 6 * s3 * s2;
    const double dp = (30 * s2 - 60 * s3 + 30 * s3 * s) / duration;
    const double ddp = (60 * s - 180 * s2 + 120 * s3) / (duration * duration);
    demo.positions.row(n) = start.transpose() + p * delta;
    demo.velocities.row(n) = dp * delta;
    demo.accelerations.row(n) = ddp * delta;
  }
  require_finite_demonstration(demo, "the minimum-jerk demonstration");
  return demo;
}

namespace {

// Second derivatives of the natural cubic spline through (t_j, y_j), by the tridiagonal
// (Thomas) solve of the continuity conditions; m_0 = m_{S-1} = 0.
Eigen::VectorXd natural_spline_moments(const Eigen::VectorXd& t, const Eigen::VectorXd& y) {
  const Eigen::Index s = t.size();
  Eigen::VectorXd m = Eigen::VectorXd::Zero(s);
  if (s < 3) return m;
  const Eigen::Index inner = s - 2;
  Eigen::VectorXd diag(inner), upper(inner), rhs(inner);
  for (Eigen::Index i = 0; i < inner; ++i) {
    const double h0 = t[i + 1] - t[i], h1 = t[i + 2] - t[i + 1];
    diag[i] = 2.0 * (h0 + h1);
    upper[i] = h1;
    rhs[i] = 6.0 * ((y[i + 2] - y[i + 1]) / h1 - (y[i + 1] - y[i]) / h0);
  }
  for (Eigen::Index i = 1; i < inner; ++i) {
    const double lower = t[i + 1] - t[i];  // h_i, the sub-diagonal of row i
    const double factor = lower / diag[i - 1];
    diag[i] -= factor * upper[i - 1];
    rhs[i] -= factor * rhs[i - 1];
  }
  m[inner] = rhs[inner - 1] / diag[inner - 1];
  for (Eigen::Index i = inner - 2; i >= 0; --i)
    m[i + 1] = (rhs[i] - upper[i] * m[i + 2]) / diag[i];
  return m;
}

}  // namespace

Demonstration resample_demonstration(const Eigen::VectorXd& times, const RowMatrixXd& positions,
                                     double dt, std::vector<std::string> joint_names) {
  const Eigen::Index samples = times.size();
  require(samples >= 2, "a demonstration needs at least 2 samples, got ", samples);
  require(positions.rows() == samples, "positions must have one row per time (", samples,
          " rows), got ", positions.rows());
  require(positions.cols() >= 1, "a demonstration needs at least one joint column");
  require_finite(times, "demonstration times");
  require_finite(positions, "demonstration positions");
  for (Eigen::Index j = 1; j < samples; ++j)
    require(times[j] > times[j - 1], "demonstration times must be strictly increasing, but t[",
            j, "] = ", times[j], " follows t[", j - 1, "] = ", times[j - 1]);
  require(joint_names.empty() || joint_names.size() == static_cast<size_t>(positions.cols()),
          "joint_names must name all ", positions.cols(), " joints, got ", joint_names.size());
  require_finite(dt, "dt");
  require(dt > 0.0, "dt must be > 0 s, got ", dt);
  const double length = times[samples - 1] - times[0];
  require(length >= dt, "the demonstration lasts ", length, " s, shorter than dt = ", dt, " s");
  // The last grid point inside the recording (with a tolerance for rounding of the times).
  const double steps = std::floor(length / dt + 1e-9);
  const TimeGrid grid(steps * dt, dt);

  const Eigen::VectorXd t = times.array() - times[0];
  const int dofs = static_cast<int>(positions.cols());
  Demonstration demo{grid, RowMatrixXd(grid.n_steps(), dofs), RowMatrixXd(grid.n_steps(), dofs),
                     RowMatrixXd(grid.n_steps(), dofs), std::move(joint_names)};
  for (int d = 0; d < dofs; ++d) {
    const Eigen::VectorXd y = positions.col(d);
    const Eigen::VectorXd m = natural_spline_moments(t, y);
    Eigen::Index j = 0;
    for (int n = 0; n < grid.n_steps(); ++n) {
      const double tn = std::min(grid.time(n), t[samples - 1]);
      while (j + 2 < samples && t[j + 1] < tn) ++j;
      const double h = t[j + 1] - t[j];
      const double a = (t[j + 1] - tn) / h, b = (tn - t[j]) / h;
      demo.positions(n, d) =
          a * y[j] + b * y[j + 1] + ((a * a * a - a) * m[j] + (b * b * b - b) * m[j + 1]) * h * h / 6;
      demo.velocities(n, d) = (y[j + 1] - y[j]) / h +
                              ((1 - 3 * a * a) * m[j] + (3 * b * b - 1) * m[j + 1]) * h / 6;
      demo.accelerations(n, d) = a * m[j] + b * m[j + 1];
    }
  }
  require_finite_demonstration(demo, "the resampled demonstration");
  return demo;
}

namespace {

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    const auto first = cell.find_first_not_of(" \t\r");
    const auto last = cell.find_last_not_of(" \t\r");
    cells.push_back(first == std::string::npos ? "" : cell.substr(first, last - first + 1));
  }
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

// strtod also reads "nan" and "inf", which are then reported as not finite, not as text.
bool parse_number(const std::string& text, double& value) {
  if (text.empty()) return false;
  char* end = nullptr;
  value = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size();
}

// A cell as a message shows it: bytes outside printable ASCII as \xNN (a NUL byte, as in a
// UTF-16 file, cut the message short), and at most 40 of them.
std::string printable(const std::string& cell) {
  std::string out;
  for (size_t i = 0; i < cell.size() && i < 40; ++i) {
    const auto byte = static_cast<unsigned char>(cell[i]);
    if (byte >= 0x20 && byte < 0x7f) {
      out += static_cast<char>(byte);
    } else {
      static const char kHex[] = "0123456789abcdef";
      out += {'\\', 'x', kHex[byte >> 4], kHex[byte & 0xf]};
    }
  }
  return cell.size() > 40 ? out + "..." : out;
}

}  // namespace

Demonstration load_demonstration_csv(const std::string& path, double dt) {
  std::error_code no_throw;
  require(!std::filesystem::is_directory(path, no_throw), "'", path,
          "' is a directory; expected a demonstration CSV file");
  std::ifstream file(path);
  require(file.good(), "cannot open demonstration CSV '", path, "'");
  std::vector<std::string> names;
  std::vector<double> times;
  std::vector<std::vector<double>> rows;
  std::string line;
  size_t line_number = 0, columns = 0;
  while (std::getline(file, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    const std::vector<std::string> cells = split_csv_line(line);
    std::vector<double> values(cells.size());
    bool numeric = true;
    for (size_t c = 0; c < cells.size(); ++c) numeric = numeric && parse_number(cells[c], values[c]);
    if (!numeric && columns == 0 && names.empty() && rows.empty()) {
      names.assign(cells.begin(), cells.end());  // the header line
      columns = cells.size();
      continue;
    }
    if (columns == 0) columns = cells.size();
    require(cells.size() == columns, path, " line ", line_number, ": expected ", columns,
            " columns (time and one per joint), got ", cells.size());
    for (size_t c = 0; c < cells.size(); ++c)
      require(parse_number(cells[c], values[c]), path, " line ", line_number, ", column ", c + 1,
              ": '", printable(cells[c]), "' is not a number");
    times.push_back(values[0]);
    rows.emplace_back(values.begin() + 1, values.end());
  }
  require(columns >= 2, path, ": expected a time column and at least one joint column, got ",
          columns, " column(s)");
  require(rows.size() >= 2, path, ": expected at least 2 samples, got ", rows.size());
  Eigen::VectorXd t(rows.size());
  RowMatrixXd y(rows.size(), columns - 1);
  for (size_t r = 0; r < rows.size(); ++r) {
    t[r] = times[r];
    for (size_t c = 0; c + 1 < columns; ++c) y(r, c) = rows[r][c];
  }
  if (!names.empty()) names.erase(names.begin());  // drop the time column's name
  try {
    return resample_demonstration(t, y, dt, names);
  } catch (const std::invalid_argument& error) {
    fail(path, ": ", error.what());
  }
}

Dmp fit_dmp(const Demonstration& demo, const DmpConfig& config, FitMethod method) {
  require(demo.n_steps() >= 2, "a demonstration needs at least 2 steps");
  require_finite(demo.positions, "demonstration positions");
  require_finite(demo.velocities, "demonstration velocities");
  require_finite(demo.accelerations, "demonstration accelerations");
  const Eigen::VectorXd y0 = demo.positions.row(0).transpose();
  const Eigen::VectorXd goal = demo.positions.row(demo.n_steps() - 1).transpose();
  Dmp dmp(y0, goal, demo.grid.duration(), config);
  require(demo.n_steps() >= dmp.n_basis(), "the demonstration has ", demo.n_steps(),
          " steps, fewer than the ", dmp.n_basis(), " basis functions to fit");

  const RowMatrixXd basis = dmp.basis_matrix(demo.grid);  // x Psi / sum Psi  (N x M)
  const Eigen::VectorXd scale = dmp.forcing_scale();
  const double tau = dmp.tau();
  Eigen::MatrixXd weights = Eigen::MatrixXd::Zero(dmp.n_dofs(), dmp.n_basis());
  // Normal equations of Eq. (2), shared by all joints; a ridge of 1e-10 of their mean diagonal
  // keeps them solvable when a basis function is barely active on the grid.
  Eigen::MatrixXd gram = basis.transpose() * basis;
  gram.diagonal().array() += 1e-10 * gram.diagonal().mean();
  const Eigen::LDLT<Eigen::MatrixXd> solver(gram);
  for (int d = 0; d < dmp.n_dofs(); ++d) {
    if (scale[d] == 0.0) continue;  // a still joint has no forcing term to fit
    // The forcing term that reproduces the demonstration, Eq. (1) solved for h(x) x (g - y0),
    // divided by (g - y0): the regression target of Eq. (2).
    const Eigen::VectorXd target =
        (tau * tau * demo.accelerations.col(d) -
         dmp.alpha_y() * (dmp.beta_y() * (goal[d] - demo.positions.col(d).array()).matrix() -
                          tau * demo.velocities.col(d))) /
        scale[d];
    if (method == FitMethod::kLeastSquares) {
      weights.row(d) = solver.solve(basis.transpose() * target).transpose();
    } else {
      // LWR: w_i = sum_n Psi_i x_n h_n / sum_n Psi_i x_n^2, with unnormalised Psi_i.
      for (int i = 0; i < dmp.n_basis(); ++i) {
        double numerator = 0.0, denominator = 0.0;
        for (int n = 0; n < demo.n_steps(); ++n) {
          const double x = dmp.phase(demo.grid.time(n));
          const double psi =
              std::exp(-std::pow(x - dmp.centres()[i], 2) / (2 * std::pow(dmp.widths()[i], 2)));
          numerator += psi * x * target[n];
          denominator += psi * x * x;
        }
        weights(d, i) = denominator > 0.0 ? numerator / denominator : 0.0;
      }
    }
  }
  dmp.set_weights(weights);
  return dmp;
}

}  // namespace pi2kcca
