# The square of the paper's Section 4 (Table 1's parameters, Case 1's bearings, the complete graph)
# flying a figure eight, the formation's heading along its tangent, with the project's
# rotating-frame terms. Not in the paper, which flies straight legs: the path, its size and period,
# the ramp, the run's length and the thresholds are this project's choices (scenarios/README.md).
# World frame: x forward, y right, z DOWN (gravity +z).
format_version: 1
name: figure_eight
description: >
  The square of Section 4 flying a figure eight (the lemniscate of Gerono, 20 m by 10 m, a loop
  every 180 s: up to 0.49 m/s and 0.11 rad/s of heading rate, turning right then left), its
  heading along the tangent; the rate ramps up from rest over the first 20 s while the
  formation is acquired; two loops, with a 2 m descent from 200 to 210 s.
seed: 2022                             # chosen
duration: 380.0                        # chosen
rates: {control_hz: 1000, integration_hz: 1000, log_hz: 100}   # chosen
gains:
  formation: {kp: 0.5, kv: 2.0,      # Table 1, law (22); leaders track their reference with the same
              rotating_frame: true} # the project's rotating-frame terms (docs/laws.md): the formation turns all along
  attitude: {kq: 1.0, kw: 10.0,      # Table 1, law (34); leaders track Q_d with the same (a choice:
                                     # the paper gives no leader tracking law)
             accel_feedforward: 1}   # the project's attitude feed-forward (docs/laws.md): followers turn
                                     # as fast as their neighbours without lagging them
defaults:
  mass: 0.80                         # kg, Table 1; parsed but unused by the double-integrator model
  inertia: [[1.0, 0.1, 0.1],         # kg m^2, Table 1 (docs/laws.md, "Inertia")
            [0.1, 0.1, 0.1],
            [0.1, 0.1, 0.9]]
  # "Random positions" (Case 1), drawn here uniformly within +-2 m of each target on every axis
  # (in the air, not on the ground), at rest, level, same heading: the spread is a choice.
  initial: {position_spread: 2.0}
agents:
  # Leaders 1, 2 and followers 3, 4 as in Section 4; the leaders' targets (a 1 m square at the
  # origin) are a choice: bearings fix the square only up to position and size.
  - {id: 1, role: leader, target: [0.0, 0.0, 0.0]}
  - {id: 2, role: leader, target: [1.0, 0.0, 0.0]}
  - {id: 3, role: follower}
  - {id: 4, role: follower}
adjacency:
  complete: 1.0                      # Table 1: a_ij = 1 for all i != j
bearings:                            # Case 1 (Section 4.1), g*_ij in the formation frame; g*_ji = -g*_ij
  - {from: 1, to: 2, g: [1.0, 0.0, 0.0]}
  - {from: 1, to: 3, g: [0.0, 0.0, 1.0]}
  - {from: 1, to: 4, g: [0.7071067811865476, 0.0, 0.7071067811865476]}
  - {from: 2, to: 3, g: [-0.7071067811865476, 0.0, 0.7071067811865476]}
  - {from: 2, to: 4, g: [0.0, 0.0, 1.0]}
  - {from: 3, to: 4, g: [1.0, 0.0, 0.0]}   # not listed in Section 4.1; the square's geometry
schedule:
  path: {shape: figure_eight, size: 10.0, period_s: 180.0, ramp_s: 20.0}   # chosen
  phases:
    - {name: acquisition, t_start: 0.0}
    - {name: loop_1, t_start: 80.0}        # the first loop ends at 200 s
    - {name: descent, t_start: 200.0, altitude: {delta: 2.0, duration: 10.0}}   # +z is down
    - {name: loop_2, t_start: 240.0}       # ... the second at 380 s
thresholds:                          # chosen
  max_bearing_error: 1.0e-2          # at the end of each phase (measured up to 6.1e-3)
  max_attitude_error: 1.0e-2
  final: {max_bearing_error: 1.0e-2, max_attitude_error: 1.0e-2}
