# The smallest formation the loader accepts: two UAVs, both leaders, one edge. A follower needs
# bearings to at least two agents that are not collinear (Lemma 1), so with two agents a
# follower's position is never unique: both are leaders, their targets 1 m apart along x, and the
# edge's bearing is what the monitor judges. The deployment example's scenario
# (docs/deployment-example.md): 200 Hz, so that a real-time flight keeps its rate on small
# computers; every number here is this project's choice. Format: scenarios/README.md.
format_version: 1
name: pair
description: >
  Two leader UAVs 1 m apart along x: acquisition from within +-1 m of their targets at rest,
  translation at 0.2 m/s along x, a 1 m climb from 30 to 35 s, then 25 s to settle.
seed: 7
duration: 60.0
rates: {control_hz: 200, integration_hz: 200, log_hz: 50}
gains:
  formation: {kp: 0.5, kv: 2.0}
  attitude: {kq: 1.0, kw: 10.0}
defaults:
  mass: 0.80
  inertia: [[0.02, 0.0, 0.0],        # kg m^2, a small quadrotor's (principal moments that a
            [0.0, 0.02, 0.0],        # rigid body can have, unlike Table 1's)
            [0.0, 0.0, 0.04]]
  initial: {position_spread: 1.0}
agents:
  - {id: 1, role: leader, target: [0.0, 0.0, 0.0]}
  - {id: 2, role: leader, target: [1.0, 0.0, 0.0]}
adjacency:
  complete: 1.0
bearings:
  - {from: 1, to: 2, g: [1.0, 0.0, 0.0]}
schedule:
  base_velocity: [0.2, 0.0, 0.0]
  phases:
    - {name: acquisition, t_start: 0.0}
    - {name: climb, t_start: 30.0, altitude: {delta: -1.0, duration: 5.0}}   # +z is down
thresholds:
  max_bearing_error: 1.0e-2
  max_attitude_error: 1.0e-2
