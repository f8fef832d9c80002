# The square of scenarios/square.yaml started from seeded random attitudes (up to 30 degrees about
# random axes, a choice: Case 1 of the paper starts from random positions only): it shows the
# attitude synchronization of Theorem 2, whose slow mode decays at about k_q / (2 k_omega) =
# 0.05 1/s with Table 1's gains. Everything else is square.yaml's, with the same split between the
# paper's numbers and this project's choices (scenarios/README.md, "Where the numbers come from").
# World frame: x forward, y right, z DOWN (gravity +z). Format: scenarios/README.md.
format_version: 1
name: square_attitude
description: >
  As square.yaml, from random attitudes up to 30 degrees (a choice). The square of the paper's
  Section 4 (Table 1, Cases 1-4) with manoeuvre sizes chosen by this project: acquisition from
  random positions within +-2 m, translation at 0.5 m/s along x, scale to 0.5 at 40 s and back
  to 1 at 80 s (5 s each), a 2 m descent from 100 to 110 s, a 90 degree heading turn about
  leader 1 from 150 to 180 s, then 30 s to settle.
seed: 2022                             # chosen
duration: 210.0                        # chosen: 30 s after the turn ends at 180 s
rates: {control_hz: 1000, integration_hz: 1000, log_hz: 100}   # chosen
gains:
  formation: {kp: 0.5, kv: 2.0}      # Table 1, law (22); leaders track their reference with the same
  attitude: {kq: 1.0, kw: 10.0}      # Table 1, law (34); leaders track Q_d with the same (a choice:
                                     # the paper gives no leader tracking law)
defaults:
  mass: 0.80                         # kg, Table 1; parsed but unused by the double-integrator model
  inertia: [[1.0, 0.1, 0.1],         # kg m^2, Table 1 (docs/laws.md, "Inertia")
            [0.1, 0.1, 0.1],
            [0.1, 0.1, 0.9]]
  # At rest, uniformly within +-2 m of the targets on every axis, tilted and turned by up to 30
  # degrees about random axes: both spreads are choices.
  initial: {position_spread: 2.0, attitude_spread_deg: 30.0}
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
  base_velocity: [0.5, 0.0, 0.0]     # m/s along x throughout; the paper gives the axis, not the speed
  phases:
    # Attitudes agree to 1e-2 only after about 60 s (a 20 s time constant), and bearings, applied in
    # the agents' synchronized frames, inherit that rate: the first phases get looser thresholds.
    # Start times from Sections 4.2-4.4; sizes, durations, profiles and thresholds are choices.
    - {name: acquisition, t_start: 0.0, max_bearing_error: 5.0e-2, max_attitude_error: 5.0e-2}
    - {name: scale_down, t_start: 40.0, scale: {to: 0.5, duration: 5.0}, max_bearing_error: 1.0e-2}
    - {name: scale_up, t_start: 80.0, scale: {to: 1.0, duration: 5.0}, max_bearing_error: 5.0e-3}
    - {name: descent, t_start: 100.0, altitude: {delta: 2.0, duration: 10.0}}   # +z is down
    - {name: rotation, t_start: 150.0, heading: {delta_deg: 90.0, duration: 30.0},
       max_bearing_error: 1.0e-2}
thresholds:                          # chosen: the paper shows errors converging "to zero" (Figure 6)
  max_bearing_error: 1.0e-3          # at the end of each phase unless the phase says otherwise
  max_attitude_error: 1.0e-2
  final: {max_bearing_error: 1.0e-2, max_attitude_error: 1.0e-2}
