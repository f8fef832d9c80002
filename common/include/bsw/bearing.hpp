// Bearing geometry of Section 2 of Sial et al. (Drones 2022) and Zhao & Zelazo (TCNS 2017):
// bearings, projections, the bearing Laplacian and its leader/follower blocks, infinitesimal
// bearing rigidity, uniqueness of the target given the leaders, Lemma 1, centroid and scale.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "bsw/quaternion.hpp"

namespace bsw {

using SparseMat = Eigen::SparseMatrix<double>;

/// An undirected edge between agent indices i < j, with weight a_ij = a_ji > 0.
struct Edge {
  int i = 0;
  int j = 0;
  double weight = 1.0;
};

/// Undirected weighted graph on agents 0..n-1. Edges are stored once, with i < j.
class Graph {
 public:
  struct Neighbor {
    int index;      ///< neighbour agent index
    int edge;       ///< index into edges()
    double weight;  ///< a_ij
    bool forward;   ///< true when this agent is edges()[edge].i
  };

  Graph() = default;
  Graph(int n, std::vector<Edge> edges);

  int size() const { return n_; }
  const std::vector<Edge>& edges() const { return edges_; }
  const std::vector<Neighbor>& neighbors(int i) const { return neighbors_[static_cast<size_t>(i)]; }
  bool connected() const;

 private:
  int n_ = 0;
  std::vector<Edge> edges_;
  std::vector<std::vector<Neighbor>> neighbors_;
};

/// g_ij = (p_j - p_i) / |p_j - p_i|, eq. (18): the unit bearing from i towards j.
inline Vec3 bearing(const Vec3& p_i, const Vec3& p_j) { return (p_j - p_i).normalized(); }

/// P_x = I - x x^T / |x|^2, eq. (20): projection onto the plane orthogonal to x.
inline Mat3 projection(const Vec3& x) {
  const Vec3 u = x.normalized();
  return Mat3::Identity() - u * u.transpose();
}

/// Desired bearing g*_ij from i's view, given the per-edge bearings g*_{edge.i edge.j}.
inline Vec3 directed_bearing(const Graph::Neighbor& nb, const std::vector<Vec3>& edge_bearings) {
  const Vec3& g = edge_bearings[static_cast<size_t>(nb.edge)];
  return nb.forward ? g : Vec3(-g);
}

/// The bearing Laplacian B (3n x 3n): B_ij = -P_{g*ij} on edges, B_ii = sum_k P_{g*ik}.
SparseMat bearing_laplacian(const Graph& graph, const std::vector<Vec3>& edge_bearings);

/// Selects rows/columns of the given agents (3 per agent) from a 3n x 3n matrix.
SparseMat block_select(const SparseMat& m, const std::vector<int>& rows, const std::vector<int>& cols);

/// The result of a rank test; rank is exact for dense tests, derived for the sparse test.
struct RigidityResult {
  bool rigid = false;
  int rank = 0;           ///< rank of the bearing rigidity matrix (= rank of B)
  int expected_rank = 0;  ///< dn - d - 1
  std::string method;     ///< "dense-eigen" or "sparse-ldlt"
};

/// Infinitesimal bearing rigidity: rank(R_B) = rank(B) = 3n - 4 (Zhao & Zelazo). Dense for
/// n <= dense_limit; above it the test factors B with its trivial motions (translation of agent 0,
/// scaling along its first bearing) removed, which is nonsingular iff the framework is rigid.
RigidityResult bearing_rigidity(const Graph& graph, const std::vector<Vec3>& edge_bearings,
                                int dense_limit = 120);

/// Rank of B computed densely (for tests and small frameworks).
int bearing_laplacian_rank(const Graph& graph, const std::vector<Vec3>& edge_bearings);

/// Uniqueness of the target given the leaders: B_FF nonsingular, then p*_F = -B_FF^-1 B_FL p*_L.
class TargetSolver {
 public:
  TargetSolver(const Graph& graph, const std::vector<Vec3>& edge_bearings,
               const std::vector<bool>& is_leader);
  bool unique() const { return unique_; }
  /// The smallest pivot of B_FF's LDL^T relative to its largest: ~0 when singular.
  double min_pivot_ratio() const { return min_pivot_ratio_; }
  /// Follower targets given all leader positions (followers' entries of `positions` are
  /// overwritten). Positions are in the frame in which the bearings are expressed.
  void solve(std::vector<Vec3>& positions) const;
  const std::vector<int>& followers() const { return followers_; }
  const std::vector<int>& leaders() const { return leaders_; }

  /// The acceleration feed-forward loop hidden in law (22): a follower uses the last received
  /// accelerations of its follower neighbours, a one-period lag. Per mode of the generalised
  /// problem B_FF x = nu Xi x the lagged loop filters the feedback with a time constant
  /// h / (gain * nu); returns nu_min (1 when there are no follower-follower edges).
  double feedforward_nu_min() const { return nu_min_; }

 private:
  std::vector<int> leaders_, followers_;
  SparseMat b_fl_;
  struct Impl;
  std::shared_ptr<const Impl> impl_;
  bool unique_ = false;
  double min_pivot_ratio_ = 0.0;
  double nu_min_ = 1.0;
};

/// Lemma 1: xi_i = sum_{j in N_i} P_{g*ij}; nonsingular unless all bearings are collinear.
Mat3 xi_matrix(const Graph& graph, const std::vector<Vec3>& edge_bearings, int i);
/// Smallest eigenvalue of xi_i (0 when singular).
double xi_min_eigenvalue(const Graph& graph, const std::vector<Vec3>& edge_bearings, int i);

/// Smallest eigenvalue of the weighted graph Laplacian grounded at the leaders, L + D with
/// D_ii = leader_weight for leaders: the slowest mode of attitude synchronization with leaders
/// that track Q_d. Linearised, each mode obeys s^2 + k_w mu s + k_q mu / 2 = 0.
double grounded_laplacian_min_eigenvalue(const Graph& graph, const std::vector<bool>& is_leader,
                                         double leader_weight);

/// Largest eigenvalue of the same grounded Laplacian: the fastest attitude mode. With the torque
/// held over a period h, omega' = -k_w lambda omega is only stable while h k_w lambda_max < 2.
double grounded_laplacian_max_eigenvalue(const Graph& graph, const std::vector<bool>& is_leader,
                                         double leader_weight);

/// The slowest decay rate [1/s] of s^2 + k_w mu s + k_q mu / 2 = 0 over mu >= mu_min: about
/// k_q / (2 k_w) when k_w^2 mu_min >> 2 k_q, and k_w mu_min / 2 (oscillating) below that.
double attitude_sync_slow_rate(double kq, double kw, double mu_min);

/// Centroid c = (1/n) sum p_i and scale s = sqrt((1/n) sum |p_i - c|^2).
Vec3 centroid(const std::vector<Vec3>& p);
double formation_scale(const std::vector<Vec3>& p);

}  // namespace bsw
