#include "bsw/sensor.hpp"

namespace bsw {

RigidBodyState extrapolate(const RigidBodyState& x, double dt_s) {
  RigidBodyState y = x;
  y.p_W += dt_s * x.v_W;
  const double angle = x.omega_B.norm() * dt_s;
  if (angle != 0.0) y.q_WB = (x.q_WB * Quat(Eigen::AngleAxisd(angle, x.omega_B.normalized()))).normalized();
  return y;
}

}  // namespace bsw
