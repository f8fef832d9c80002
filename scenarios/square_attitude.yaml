# The square of scenarios/square.yaml started from seeded random attitudes (up to 30 degrees about
# random axes): it shows the attitude synchronization of Theorem 2, whose slow mode decays at
# about k_q / (2 k_omega) = 0.05 1/s with Table 1's gains. World frame: x forward, y right, z DOWN (gravity +z). Format:
# scenarios/README.md.
format_version: 1
name: square_attitude
description: >
  As square.yaml, from random attitudes. Table 1 and Cases 1-4: acquisition from random positions, scale down at 40 s and up at 80 s,
  descent from 100 to 110 s, 90 degree heading rotation from 150 to 180 s, then 30 s to settle.
seed: 2022
duration: 210.0
rates: {control_hz: 1000, integration_hz: 1000, log_hz: 100}
gains:
  formation: {kp: 0.5, kv: 2.0}      # law (22); leaders track their reference with the same
  attitude: {kq: 1.0, kw: 10.0}      # law (34); leaders track Q_d with the same
defaults:
  mass: 0.80                         # kg
  inertia: [[1.0, 0.1, 0.1],         # kg m^2, Table 1 (see README on its principal moments)
            [0.1, 0.1, 0.1],
            [0.1, 0.1, 0.9]]
  # At rest, within +-2 m of the targets, tilted and turned by up to 30 degrees about random axes.
  initial: {position_spread: 2.0, attitude_spread_deg: 30.0}
agents:
  - {id: 1, role: leader, target: [0.0, 0.0, 0.0]}
  - {id: 2, role: leader, target: [1.0, 0.0, 0.0]}
  - {id: 3, role: follower}
  - {id: 4, role: follower}
adjacency:
  complete: 1.0                      # a_ij = 1 for all i != j
bearings:                            # Case 1, g*_ij in the formation frame; g*_ji = -g*_ij
  - {from: 1, to: 2, g: [1.0, 0.0, 0.0]}
  - {from: 1, to: 3, g: [0.0, 0.0, 1.0]}
  - {from: 1, to: 4, g: [0.7071067811865476, 0.0, 0.7071067811865476]}
  - {from: 2, to: 3, g: [-0.7071067811865476, 0.0, 0.7071067811865476]}
  - {from: 2, to: 4, g: [0.0, 0.0, 1.0]}
  - {from: 3, to: 4, g: [1.0, 0.0, 0.0]}   # not listed in the paper; the square's geometry
schedule:
  base_velocity: [0.5, 0.0, 0.0]     # m/s, translation along x throughout
  phases:
    # Attitudes agree to 1e-2 only after about 60 s (a 20 s time constant), and bearings, applied in
    # the agents' synchronized frames, inherit that rate: the first phases get looser thresholds.
    - {name: acquisition, t_start: 0.0, max_bearing_error: 5.0e-2, max_attitude_error: 5.0e-2}
    - {name: scale_down, t_start: 40.0, scale: {to: 0.5, duration: 5.0}, max_bearing_error: 1.0e-2}
    - {name: scale_up, t_start: 80.0, scale: {to: 1.0, duration: 5.0}, max_bearing_error: 5.0e-3}
    - {name: descent, t_start: 100.0, altitude: {delta: 2.0, duration: 10.0}}   # +z is down
    - {name: rotation, t_start: 150.0, heading: {delta_deg: 90.0, duration: 30.0},
       max_bearing_error: 1.0e-2}
thresholds:
  max_bearing_error: 1.0e-3          # at the end of each phase unless the phase says otherwise
  max_attitude_error: 1.0e-2
  final: {max_bearing_error: 1.0e-2, max_attitude_error: 1.0e-2}
