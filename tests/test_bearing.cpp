// Bearing geometry on frameworks whose answers are known, and invariants on random ones.
#include <catch2/catch.hpp>

#include <cmath>

#include <Eigen/Eigenvalues>

#include "bsw/bearing.hpp"
#include "bsw/rng.hpp"

using namespace bsw;

namespace {

/// The paper's square: p1 = 0, p2 = (1,0,0), p3 = (0,0,1), p4 = (1,0,1) (indices 0..3).
const std::vector<Vec3> kSquare{{0, 0, 0}, {1, 0, 0}, {0, 0, 1}, {1, 0, 1}};

std::vector<Vec3> bearings_of(const Graph& g, const std::vector<Vec3>& p) {
  std::vector<Vec3> b;
  for (const Edge& e : g.edges()) b.push_back(bearing(p[static_cast<size_t>(e.i)], p[static_cast<size_t>(e.j)]));
  return b;
}

Graph complete(int n) {
  std::vector<Edge> e;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) e.push_back({i, j, 1.0});
  }
  return Graph(n, e);
}

Eigen::VectorXd stack(const std::vector<Vec3>& p) {
  Eigen::VectorXd v(3 * static_cast<Eigen::Index>(p.size()));
  for (size_t i = 0; i < p.size(); ++i) v.segment<3>(3 * static_cast<Eigen::Index>(i)) = p[i];
  return v;
}

}  // namespace

TEST_CASE("The paper's square (K4) is infinitesimally bearing rigid and unique given leaders 1 and 2", "[bearing]") {
  const Graph g = complete(4);
  const std::vector<Vec3> b = bearings_of(g, kSquare);
  const RigidityResult r = bearing_rigidity(g, b);
  CHECK(r.rank == 8);
  CHECK(r.expected_rank == 8);
  CHECK(r.rigid);
  const TargetSolver solver(g, b, {true, true, false, false});
  REQUIRE(solver.unique());
  std::vector<Vec3> p{{0, 0, 0}, {1, 0, 0}, {9, 9, 9}, {9, 9, 9}};
  solver.solve(p);
  CHECK((p[2] - Vec3(0, 0, 1)).norm() < 1e-14);
  CHECK((p[3] - Vec3(1, 0, 1)).norm() < 1e-14);
  // The leaders' separation sets the scale: leaders at twice the distance double the square.
  std::vector<Vec3> q{{5, 0, 0}, {7, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  solver.solve(q);
  CHECK((q[2] - Vec3(5, 0, 2)).norm() < 1e-13);
  CHECK((q[3] - Vec3(7, 0, 2)).norm() < 1e-13);
  for (int i = 0; i < 4; ++i) CHECK(xi_min_eigenvalue(g, b, i) > 0.1);
}

TEST_CASE("A square cycle without diagonals is neither rigid nor unique (it stretches)", "[bearing]") {
  const Graph g(4, {{0, 1, 1.0}, {1, 3, 1.0}, {2, 3, 1.0}, {0, 2, 1.0}});
  const std::vector<Vec3> b = bearings_of(g, kSquare);
  const RigidityResult r = bearing_rigidity(g, b);
  CHECK_FALSE(r.rigid);
  CHECK(r.rank < 8);
  CHECK(bearing_laplacian_rank(g, b) == 7);  // one motion beyond translation and scaling: the stretch
  CHECK_FALSE(TargetSolver(g, b, {true, true, false, false}).unique());
  CHECK_FALSE(bearing_rigidity(g, b, /*dense_limit=*/0).rigid);  // the sparse test agrees
}

TEST_CASE("Lemma 1: a follower whose bearings are collinear has a singular xi_i", "[bearing]") {
  // Agent 2 sits on the segment from 0 to 1 and sees only those two: bearings +x and -x.
  const std::vector<Vec3> p{{0, 0, 0}, {2, 0, 0}, {1, 0, 0}, {1, 0, 1}};
  const Graph g(4, {{0, 1, 1.0}, {0, 2, 1.0}, {1, 2, 1.0}, {0, 3, 1.0}, {1, 3, 1.0}});
  const std::vector<Vec3> b = bearings_of(g, p);
  CHECK(std::abs(xi_min_eigenvalue(g, b, 2)) < 1e-15);
  CHECK(xi_min_eigenvalue(g, b, 3) > 0.1);
  CHECK(std::abs(xi_matrix(g, b, 2).determinant()) < 1e-15);
}

TEST_CASE("Bearing Laplacian: B (1 (x) I) = 0 and B p* = 0 unchanged by translation and scaling", "[bearing]") {
  SplitMix64 r(21);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 4 + trial % 5;
    std::vector<Vec3> p;
    for (int i = 0; i < n; ++i) p.push_back({r.normal(), r.normal(), r.normal()});
    const Graph g = complete(n);
    const std::vector<Vec3> b = bearings_of(g, p);
    const Eigen::MatrixXd B = Eigen::MatrixXd(bearing_laplacian(g, b));
    CHECK((B - B.transpose()).norm() == 0.0);
    for (int axis = 0; axis < 3; ++axis) {
      std::vector<Vec3> t(static_cast<size_t>(n), Vec3::Unit(axis));
      CHECK((B * stack(t)).norm() < 1e-12);
    }
    CHECK((B * stack(p)).norm() < 1e-12 * stack(p).norm());
    std::vector<Vec3> moved;
    for (const Vec3& x : p) moved.push_back(2.5 * x + Vec3(1, -2, 3));
    CHECK((Eigen::MatrixXd(bearing_laplacian(g, bearings_of(g, moved))) - B).norm() < 1e-12);
    // Generic points in a complete graph are rigid: rank 3n - 4, dense and sparse agree.
    CHECK(bearing_rigidity(g, b).rank == 3 * n - 4);
    CHECK(bearing_rigidity(g, b, 0).rigid);
    // Centroid and scale: translation moves the centroid, scaling scales the scale.
    CHECK((centroid(moved) - (2.5 * centroid(p) + Vec3(1, -2, 3))).norm() < 1e-12);
    CHECK(std::abs(formation_scale(moved) - 2.5 * formation_scale(p)) < 1e-12);
  }
}

TEST_CASE("Sparse rigidity test agrees with the dense rank on sparse random graphs", "[bearing]") {
  SplitMix64 r(22);
  int rigid = 0, not_rigid = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 6 + trial % 7;
    std::vector<Vec3> p;
    for (int i = 0; i < n; ++i) p.push_back({r.normal(), r.normal(), r.normal()});
    std::vector<Edge> e;
    for (int i = 1; i < n; ++i) e.push_back({static_cast<int>(r.next() % static_cast<std::uint64_t>(i)), i, 1.0});  // a tree
    const int extra = static_cast<int>(r.next() % static_cast<std::uint64_t>(n + 2));
    for (int k = 0; k < extra; ++k) {
      const int a = static_cast<int>(r.next() % static_cast<std::uint64_t>(n));
      const int c = static_cast<int>(r.next() % static_cast<std::uint64_t>(n));
      if (a != c) e.push_back({a, c, 1.0});
    }
    std::sort(e.begin(), e.end(), [](const Edge& x, const Edge& y) {
      return std::minmax(x.i, x.j) < std::minmax(y.i, y.j);
    });
    e.erase(std::unique(e.begin(), e.end(), [](const Edge& x, const Edge& y) {
              return std::minmax(x.i, x.j) == std::minmax(y.i, y.j);
            }), e.end());
    const Graph g(n, e);
    const std::vector<Vec3> b = bearings_of(g, p);
    const bool dense = bearing_rigidity(g, b).rigid;
    CHECK(bearing_rigidity(g, b, 0).rigid == dense);
    (dense ? rigid : not_rigid) += 1;
  }
  CHECK(rigid > 5);  // both outcomes were exercised
  CHECK(not_rigid > 5);
}

TEST_CASE("Feed-forward nu_min is the smallest eigenvalue of B_FF x = nu Xi x", "[bearing]") {
  SplitMix64 r(23);
  const int n = 9;
  std::vector<Vec3> p;
  for (int i = 0; i < n; ++i) p.push_back({r.normal(), r.normal(), r.normal()});
  const Graph g = complete(n);
  const std::vector<Vec3> b = bearings_of(g, p);
  std::vector<bool> leader(n, false);
  leader[0] = leader[1] = true;
  const TargetSolver solver(g, b, leader);
  REQUIRE(solver.unique());
  std::vector<int> f;
  for (int i = 2; i < n; ++i) f.push_back(i);
  const Eigen::MatrixXd bff = Eigen::MatrixXd(block_select(bearing_laplacian(g, b), f, f));
  Eigen::MatrixXd xi = Eigen::MatrixXd::Zero(bff.rows(), bff.cols());
  for (Eigen::Index k = 0; k < bff.rows(); k += 3) xi.block<3, 3>(k, k) = bff.block<3, 3>(k, k);
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(bff, xi);
  CHECK(solver.feedforward_nu_min() == Approx(es.eigenvalues()(0)).epsilon(1e-8));
  // Recovering the followers from the leaders reproduces the framework.
  std::vector<Vec3> q = p;
  for (int i = 2; i < n; ++i) q[static_cast<size_t>(i)].setZero();
  solver.solve(q);
  for (int i = 0; i < n; ++i) CHECK((q[static_cast<size_t>(i)] - p[static_cast<size_t>(i)]).norm() < 1e-10);
}

TEST_CASE("Grounded Laplacian: smallest eigenvalue and the attitude synchronization rate", "[bearing]") {
  // Path 0 - 1 - 2 grounded at 0 with weight 1: L + D = [[2,-1,0],[-1,2,-1],[0,-1,1]].
  const Graph g(3, {{0, 1, 1.0}, {1, 2, 1.0}});
  Eigen::Matrix3d m;
  m << 2, -1, 0, -1, 2, -1, 0, -1, 1;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m);
  CHECK(grounded_laplacian_min_eigenvalue(g, {true, false, false}, 1.0) == Approx(es.eigenvalues()(0)).epsilon(1e-10));
  // Table 1: overdamped modes decay at about k_q / (2 k_w) = 0.05 1/s.
  CHECK(attitude_sync_slow_rate(1.0, 10.0, 4.0) == Approx(0.05).epsilon(0.01));
  CHECK(attitude_sync_slow_rate(1.0, 10.0, 0.01) == Approx(0.05));  // underdamped: k_w mu / 2
}

TEST_CASE("Attitude synchronization rate depends on the graph: exact values on small grounded graphs", "[bearing][theorem2]") {
  // Expected values computed independently (mpmath, 30 digits: the smallest eigenvalue of the
  // matrix L + D written out below, then the roots of s^2 + k_w mu s + k_q mu / 2), and checked
  // here also as roots of that polynomial. The gains are chosen so that k_q / (2 k_w), the graph-
  // free approximation, is wrong by 2% to 2000%: a function of the gains alone fails every case.
  struct Case {
    const char* name;
    Graph graph;
    std::vector<bool> leader;
    double leader_weight, kq, kw;
    double mu, rate;  // exact
  };
  const std::vector<Case> cases{
      // Path 0-1-2 grounded at 0: L + D = [[2,-1,0],[-1,2,-1],[0,-1,1]], mu = 4 sin^2(pi/14).
      // Underdamped (k_w^2 mu < 2 k_q): both roots have real part -k_w mu / 2.
      {"path grounded at an end", Graph(3, {{0, 1, 1.0}, {1, 2, 1.0}}), {true, false, false}, 1.0, 4.0, 1.0,
       0.19806226419516174753, 0.099031132097580873764},
      // Triangle grounded at 0 with weight 0.5: L + D = [[2.5,-1,-1],[-1,2,-1],[-1,-1,2]],
      // mu = (3.5 - sqrt(10.25)) / 2 (the mode (a, b, b)). Overdamped: roots -0.627 and -0.119.
      {"triangle, leader weight 1/2", Graph(3, {{0, 1, 1.0}, {0, 2, 1.0}, {1, 2, 1.0}}), {true, false, false}, 0.5,
       1.0, 5.0, 0.14921894064178782838, 0.11897087449921916918},
      // The paper's K4 with leaders 0 and 1, Table 1's gains: mu = (5 - sqrt(17)) / 2 (the mode
      // (a, a, b, b)), roots -4.334 and -0.0506, close to but not k_q / (2 k_w) = 0.05.
      {"K4, two leaders (Section 4)", Graph(4, {{0, 1, 1.0}, {0, 2, 1.0}, {0, 3, 1.0}, {1, 2, 1.0}, {1, 3, 1.0}, {2, 3, 1.0}}),
       {true, true, false, false}, 1.0, 1.0, 10.0, 0.43844718719116972509, 0.050583581977586640538},
      // Weighted path 0 -(2)- 1 -(0.5)- 2 grounded at 0: L + D = [[3,-2,0],[-2,2.5,-0.5],[0,-0.5,0.5]].
      // Underdamped: rate k_w mu / 2 = mu for k_w = 2.
      {"weighted path", Graph(3, {{0, 1, 2.0}, {1, 2, 0.5}}), {true, false, false}, 1.0, 1.0, 2.0,
       0.20871215252207999671, 0.20871215252207999671},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    const double mu = grounded_laplacian_min_eigenvalue(c.graph, c.leader, c.leader_weight);
    CHECK(mu == Approx(c.mu).epsilon(1e-10));
    const double rate = attitude_sync_slow_rate(c.kq, c.kw, c.mu);
    CHECK(rate == Approx(c.rate).epsilon(1e-12));
    CHECK(std::abs(rate - c.kq / (2.0 * c.kw)) > 5e-4);  // the graph-free answer is not this one
    // -rate is the real part of the slow root: a root itself when overdamped, the half-sum of the
    // pair when underdamped.
    const double b = c.kw * c.mu, k = 0.5 * c.kq * c.mu;
    if (b * b >= 4.0 * k) {
      CHECK(std::abs(rate * rate - b * rate + k) < 1e-14);
    } else {
      CHECK(rate == Approx(0.5 * b).epsilon(1e-14));
    }
  }
  // Leader weight: with the leaders grounded harder the slow mode speeds up (triangle, weights
  // 0.5 and 2: mu = ((3 + w) - sqrt((3 + w)^2 - 4 w)) / 2).
  const Graph tri(3, {{0, 1, 1.0}, {0, 2, 1.0}, {1, 2, 1.0}});
  CHECK(grounded_laplacian_min_eigenvalue(tri, {true, false, false}, 2.0) == Approx((5.0 - std::sqrt(17.0)) / 2.0).epsilon(1e-10));
}
