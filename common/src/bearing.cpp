#include "bsw/bearing.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>

namespace bsw {

Graph::Graph(int n, std::vector<Edge> edges) : n_(n), edges_(std::move(edges)) {
  neighbors_.assign(static_cast<size_t>(n), {});
  for (size_t e = 0; e < edges_.size(); ++e) {
    Edge& ed = edges_[e];
    if (ed.i == ed.j || ed.i < 0 || ed.j < 0 || ed.i >= n || ed.j >= n) {
      throw std::invalid_argument("Graph: edge with invalid endpoints");
    }
    if (ed.i > ed.j) std::swap(ed.i, ed.j);
    neighbors_[static_cast<size_t>(ed.i)].push_back({ed.j, static_cast<int>(e), ed.weight, true});
    neighbors_[static_cast<size_t>(ed.j)].push_back({ed.i, static_cast<int>(e), ed.weight, false});
  }
  for (auto& nbs : neighbors_) {
    std::sort(nbs.begin(), nbs.end(),
              [](const Neighbor& a, const Neighbor& b) { return a.index < b.index; });
  }
}

bool Graph::connected() const {
  if (n_ == 0) return true;
  std::vector<bool> seen(static_cast<size_t>(n_), false);
  std::vector<int> stack{0};
  seen[0] = true;
  int count = 1;
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    for (const auto& nb : neighbors(i)) {
      if (!seen[static_cast<size_t>(nb.index)]) {
        seen[static_cast<size_t>(nb.index)] = true;
        ++count;
        stack.push_back(nb.index);
      }
    }
  }
  return count == n_;
}

SparseMat bearing_laplacian(const Graph& graph, const std::vector<Vec3>& edge_bearings) {
  const int n = graph.size();
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(graph.edges().size() * 36);
  for (size_t e = 0; e < graph.edges().size(); ++e) {
    const Edge& ed = graph.edges()[e];
    const Mat3 p = projection(edge_bearings[e]);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        t.emplace_back(3 * ed.i + r, 3 * ed.i + c, p(r, c));
        t.emplace_back(3 * ed.j + r, 3 * ed.j + c, p(r, c));
        t.emplace_back(3 * ed.i + r, 3 * ed.j + c, -p(r, c));
        t.emplace_back(3 * ed.j + r, 3 * ed.i + c, -p(r, c));
      }
    }
  }
  SparseMat b(3 * n, 3 * n);
  b.setFromTriplets(t.begin(), t.end());
  return b;
}

namespace {

/// Selection matrix (3n x 3k) picking the coordinates of the given agents.
SparseMat selector(int n, const std::vector<int>& agents) {
  SparseMat s(3 * n, 3 * static_cast<int>(agents.size()));
  std::vector<Eigen::Triplet<double>> t;
  for (size_t k = 0; k < agents.size(); ++k) {
    for (int r = 0; r < 3; ++r) t.emplace_back(3 * agents[k] + r, 3 * static_cast<int>(k) + r, 1.0);
  }
  s.setFromTriplets(t.begin(), t.end());
  return s;
}

/// LDL^T of a symmetric positive semidefinite matrix; returns min |d| / max |d| (0 if failed).
double pivot_ratio(const Eigen::SimplicialLDLT<SparseMat>& ldlt) {
  if (ldlt.info() != Eigen::Success) return 0.0;
  const Eigen::VectorXd d = ldlt.vectorD();
  if (d.size() == 0) return 1.0;
  const double dmax = d.cwiseAbs().maxCoeff();
  if (dmax <= 0.0 || d.minCoeff() <= 0.0) return 0.0;
  return d.minCoeff() / dmax;
}

constexpr double kPivotTolerance = 1e-10;

}  // namespace

SparseMat block_select(const SparseMat& m, const std::vector<int>& rows, const std::vector<int>& cols) {
  const int n = static_cast<int>(m.rows() / 3);
  const SparseMat sr = selector(n, rows);
  const SparseMat sc = selector(n, cols);
  return SparseMat(sr.transpose() * m * sc);
}

int bearing_laplacian_rank(const Graph& graph, const std::vector<Vec3>& edge_bearings) {
  const Eigen::MatrixXd b = Eigen::MatrixXd(bearing_laplacian(graph, edge_bearings));
  if (b.size() == 0) return 0;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(b, Eigen::EigenvaluesOnly);
  const Eigen::VectorXd ev = es.eigenvalues();
  const double tol = 1e-9 * std::max(1.0, ev.cwiseAbs().maxCoeff());
  return static_cast<int>((ev.array() > tol).count());
}

RigidityResult bearing_rigidity(const Graph& graph, const std::vector<Vec3>& edge_bearings,
                                int dense_limit) {
  RigidityResult r;
  const int n = graph.size();
  r.expected_rank = 3 * n - 4;
  if (n < 2) {
    r.method = "trivial";
    return r;
  }
  if (n <= dense_limit) {
    r.method = "dense-eigen";
    r.rank = bearing_laplacian_rank(graph, edge_bearings);
    r.rigid = r.rank == r.expected_rank;
    return r;
  }
  // Remove the trivial motions: agent 0's position (translation) and agent b's coordinate along
  // g*_0b (scaling). Both maps from trivial motions to these 4 coordinates are bijective, so for a
  // PSD B the reduced matrix is nonsingular iff null(B) is exactly the trivial motions.
  r.method = "sparse-ldlt";
  if (graph.neighbors(0).empty()) return r;
  const auto& nb = graph.neighbors(0).front();
  const Vec3 g = directed_bearing(nb, edge_bearings);
  const Vec3 u1 = g.unitOrthogonal();
  const Vec3 u2 = g.cross(u1);
  std::vector<Eigen::Triplet<double>> t;
  int col = 0;
  for (int a = 1; a < n; ++a) {
    if (a == nb.index) {
      for (const Vec3& u : {u1, u2}) {
        for (int k = 0; k < 3; ++k) t.emplace_back(3 * a + k, col, u(k));
        ++col;
      }
    } else {
      for (int k = 0; k < 3; ++k) t.emplace_back(3 * a + k, col++, 1.0);
    }
  }
  SparseMat basis(3 * n, col);
  basis.setFromTriplets(t.begin(), t.end());
  const SparseMat reduced = basis.transpose() * bearing_laplacian(graph, edge_bearings) * basis;
  Eigen::SimplicialLDLT<SparseMat> ldlt(reduced);
  const double ratio = pivot_ratio(ldlt);
  r.rigid = ratio > kPivotTolerance;
  // With the reduced matrix nonsingular the rank is exactly 3n - 4; otherwise at most 3n - 5.
  r.rank = r.rigid ? r.expected_rank : r.expected_rank - 1;
  return r;
}

struct TargetSolver::Impl {
  Eigen::SimplicialLDLT<SparseMat> ldlt;
};

TargetSolver::TargetSolver(const Graph& graph, const std::vector<Vec3>& edge_bearings,
                           const std::vector<bool>& is_leader) {
  for (int i = 0; i < graph.size(); ++i) {
    (is_leader[static_cast<size_t>(i)] ? leaders_ : followers_).push_back(i);
  }
  auto impl = std::make_shared<Impl>();
  if (followers_.empty()) {
    unique_ = true;
    min_pivot_ratio_ = 1.0;
    impl_ = impl;
    return;
  }
  const SparseMat b = bearing_laplacian(graph, edge_bearings);
  const SparseMat b_ff = block_select(b, followers_, followers_);
  b_fl_ = block_select(b, followers_, leaders_);
  impl->ldlt.compute(b_ff);
  min_pivot_ratio_ = pivot_ratio(impl->ldlt);
  unique_ = min_pivot_ratio_ > kPivotTolerance;
  impl_ = impl;
  if (!unique_) return;

  // nu_min of B_FF x = nu Xi x by inverse iteration, Xi = block diagonal of B_FF.
  const Eigen::Index m = b_ff.rows();
  SparseMat xi(m, m);
  {
    std::vector<Eigen::Triplet<double>> t;
    for (int k = 0; k < b_ff.outerSize(); ++k) {
      for (SparseMat::InnerIterator it(b_ff, k); it; ++it) {
        if (it.row() / 3 == it.col() / 3) t.emplace_back(static_cast<int>(it.row()), static_cast<int>(it.col()), it.value());
      }
    }
    xi.setFromTriplets(t.begin(), t.end());
  }
  Eigen::VectorXd x(m);
  for (Eigen::Index k = 0; k < m; ++k) x(k) = 1.0 + 0.1 * std::sin(0.7 * static_cast<double>(k));
  double nu = std::numeric_limits<double>::infinity();
  for (int it = 0; it < 2000; ++it) {
    x = impl->ldlt.solve(Eigen::VectorXd(xi * x));
    x /= std::sqrt(x.dot(xi * x));
    const double next = x.dot(b_ff * x);
    if (std::abs(next - nu) <= 1e-12 * std::abs(next)) {
      nu = next;
      break;
    }
    nu = next;
  }
  nu_min_ = std::min(1.0, nu);
}

void TargetSolver::solve(std::vector<Vec3>& positions) const {
  if (followers_.empty()) return;
  Eigen::VectorXd p_l(3 * static_cast<Eigen::Index>(leaders_.size()));
  for (size_t k = 0; k < leaders_.size(); ++k) p_l.segment<3>(3 * static_cast<Eigen::Index>(k)) = positions[static_cast<size_t>(leaders_[k])];
  const Eigen::VectorXd p_f = impl_->ldlt.solve(Eigen::VectorXd(-(b_fl_ * p_l)));
  for (size_t k = 0; k < followers_.size(); ++k) positions[static_cast<size_t>(followers_[k])] = p_f.segment<3>(3 * static_cast<Eigen::Index>(k));
}

double grounded_laplacian_min_eigenvalue(const Graph& graph, const std::vector<bool>& is_leader,
                                         double leader_weight) {
  const int n = graph.size();
  std::vector<Eigen::Triplet<double>> t;
  for (const Edge& e : graph.edges()) {
    t.emplace_back(e.i, e.i, e.weight);
    t.emplace_back(e.j, e.j, e.weight);
    t.emplace_back(e.i, e.j, -e.weight);
    t.emplace_back(e.j, e.i, -e.weight);
  }
  for (int i = 0; i < n; ++i) {
    if (is_leader[static_cast<size_t>(i)]) t.emplace_back(i, i, leader_weight);
  }
  SparseMat l(n, n);
  l.setFromTriplets(t.begin(), t.end());
  Eigen::SimplicialLDLT<SparseMat> ldlt(l);
  if (pivot_ratio(ldlt) <= kPivotTolerance) return 0.0;
  // Inverse iteration: the largest eigenvalue of (L + D)^-1.
  Eigen::VectorXd x = Eigen::VectorXd::Ones(n);
  double mu = std::numeric_limits<double>::infinity();
  for (int it = 0; it < 5000; ++it) {
    x = ldlt.solve(x);
    x.normalize();
    const double next = x.dot(l * x);
    if (std::abs(next - mu) <= 1e-12 * std::abs(next)) return next;
    mu = next;
  }
  return mu;
}

double grounded_laplacian_max_eigenvalue(const Graph& graph, const std::vector<bool>& is_leader,
                                         double leader_weight) {
  const int n = graph.size();
  // Power iteration on (L + D) x, applied edge by edge.
  Eigen::VectorXd x(n), y(n);
  for (int i = 0; i < n; ++i) x(i) = 1.0 + 0.37 * std::sin(1.3 * i);  // not orthogonal to the top mode
  double lambda = 0.0;
  for (int it = 0; it < 5000; ++it) {
    for (int i = 0; i < n; ++i) y(i) = is_leader[static_cast<size_t>(i)] ? leader_weight * x(i) : 0.0;
    for (const Edge& e : graph.edges()) {
      const double d = e.weight * (x(e.i) - x(e.j));
      y(e.i) += d;
      y(e.j) -= d;
    }
    const double next = x.dot(y) / x.squaredNorm();
    x = y / y.norm();
    if (std::abs(next - lambda) <= 1e-10 * std::abs(next)) return next;
    lambda = next;
  }
  return lambda;
}

double attitude_sync_slow_rate(double kq, double kw, double mu_min) {
  const double b = kw * mu_min, c = 0.5 * kq * mu_min;
  const double disc = b * b - 4.0 * c;
  return disc <= 0.0 ? 0.5 * b : 0.5 * (b - std::sqrt(disc));
}

Mat3 xi_matrix(const Graph& graph, const std::vector<Vec3>& edge_bearings, int i) {
  Mat3 xi = Mat3::Zero();
  for (const auto& nb : graph.neighbors(i)) xi += projection(directed_bearing(nb, edge_bearings));
  return xi;
}

double xi_min_eigenvalue(const Graph& graph, const std::vector<Vec3>& edge_bearings, int i) {
  Eigen::SelfAdjointEigenSolver<Mat3> es(xi_matrix(graph, edge_bearings, i), Eigen::EigenvaluesOnly);
  return es.eigenvalues()(0);
}

Vec3 centroid(const std::vector<Vec3>& p) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& x : p) c += x;
  return p.empty() ? c : Vec3(c / static_cast<double>(p.size()));
}

double formation_scale(const std::vector<Vec3>& p) {
  if (p.empty()) return 0.0;
  const Vec3 c = centroid(p);
  double s = 0.0;
  for (const Vec3& x : p) s += (x - c).squaredNorm();
  return std::sqrt(s / static_cast<double>(p.size()));
}

}  // namespace bsw
