# The square of the paper's Section 4 (Table 1's parameters, Case 1's bearings, the complete graph)
# flying through waypoints joined by a smooth spline, the formation's heading along its tangent,
# with the project's rotating-frame terms and attitude feed-forward, and coming to rest at the
# last waypoint. Not in the paper, which flies straight legs: the waypoints, the speed, the ramps,
# the climb on the way, the run's length and the thresholds are this project's choices
# (scenarios/README.md). World frame: x forward, y right, z DOWN (gravity +z).
format_version: 1
name: waypoints
description: >
  The square of Section 4, acquired at rest, then flying a slalom through five waypoints at
  0.3 m/s from 40 s, its heading along the tangent (right, left, right, then back along +x),
  climbing 2 m on the way, and coming to rest at the last waypoint, 32 m on, at 191 s.
seed: 2022                             # chosen
duration: 240.0                        # chosen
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
  path: {shape: waypoints, points: [[8.0, 3.0], [14.0, 8.0], [20.0, 3.0], [26.0, -3.0], [32.0, 0.0]],   # chosen:
         speed: 0.3, start_s: 40.0, ramp_s: 20.0}  # metres from the start, world x, y (39.4 m of spline)
  phases:
    - {name: acquisition, t_start: 0.0}
    - {name: slalom, t_start: 40.0}
    - {name: climb, t_start: 100.0, altitude: {delta: -2.0, duration: 10.0}}
    - {name: slalom_on, t_start: 120.0}
    - {name: at_rest, t_start: 200.0}
thresholds:                          # chosen
  max_bearing_error: 1.0e-3          # at the end of each phase, as the square's
  max_attitude_error: 1.0e-2
  final: {max_bearing_error: 1.0e-2, max_attitude_error: 1.0e-2}
