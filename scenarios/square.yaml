# The square of the paper's Section 4 (Sial et al., Drones 2022): four quadrotors, leaders 1 and 2,
# followers 3 and 4, the complete graph K4, the mass, inertia and gains of Table 1, the bearings of
# Case 1 and the times of Cases 1-4 (scaling at 40 and 80 s, descent 100-110 s, turn 150-180 s).
# The paper gives no sizes for the manoeuvres: the speed, the scale factors and their 5 s, the 2 m
# of descent and its smooth profile, the 90 degree turn about leader 1, the +-2 m initial spread,
# the 210 s, the seed, the rates and the pass thresholds are this project's choices
# (scenarios/README.md, "Where the numbers come from").
# World frame: x forward, y right, z DOWN (gravity +z). Format: scenarios/README.md.
format_version: 1
name: square
description: >
  The square of the paper's Section 4 (Table 1, Cases 1-4) with manoeuvre sizes chosen by this
  project: acquisition from random positions within +-2 m, translation at 0.5 m/s along x,
  scale to 0.5 at 40 s and back to 1 at 80 s (5 s each), a 2 m descent from 100 to 110 s,
  a 90 degree heading turn about leader 1 from 150 to 180 s, then 30 s to settle.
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
  base_velocity: [0.5, 0.0, 0.0]     # m/s along x throughout; the paper gives the axis, not the speed
  phases:
    # Start times from Sections 4.2-4.4; the sizes, the durations of the scalings and the smooth
    # (quintic) profiles are choices. The paper descends "abruptly" at 100-110 s; here the 2 m
    # follow a smooth profile over that whole window.
    - {name: acquisition, t_start: 0.0}
    - {name: scale_down, t_start: 40.0, scale: {to: 0.5, duration: 5.0}}
    - {name: scale_up, t_start: 80.0, scale: {to: 1.0, duration: 5.0}}
    - {name: descent, t_start: 100.0, altitude: {delta: 2.0, duration: 10.0}}   # +z is down
    - {name: rotation, t_start: 150.0, heading: {delta_deg: 90.0, duration: 30.0},
       max_bearing_error: 1.0e-2}
thresholds:                          # chosen: the paper shows errors converging "to zero" (Figure 6)
  max_bearing_error: 1.0e-3          # at the end of each phase unless the phase says otherwise
  max_attitude_error: 1.0e-2
  final: {max_bearing_error: 1.0e-2, max_attitude_error: 1.0e-2}
