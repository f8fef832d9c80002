# The square of square.yaml measured by sensors as a UAV has them: every noise, rate, latency and
# dropout below is this project's choice of a plausible value (scenarios/README.md, "Realistic
# sensors"); the paper's measurements are exact. Everything else is square.yaml's.
# World frame: x forward, y right, z DOWN (gravity +z). Format: scenarios/README.md.
format_version: 1
name: square_sensors
description: >
  The square of square.yaml with noisy, slower, late and lossy sensors and biased gyros:
  the square of the paper's Section 4 (Table 1, Cases 1-4) with manoeuvre sizes chosen by this
  project: acquisition from random positions within +-2 m, translation at 0.5 m/s along x,
  scale to 0.5 at 40 s and back to 1 at 80 s (5 s each), a 2 m descent from 100 to 110 s,
  a 90 degree heading turn about leader 1 from 150 to 180 s, then 30 s to settle.
seed: 2022                             # chosen
duration: 210.0                        # chosen: 30 s after the turn ends at 180 s
rates: {control_hz: 1000, integration_hz: 1000, log_hz: 100}   # chosen
sensor:                              # chosen, none of these is the paper's
  bearing_sigma_deg: 0.5             # a camera's angular noise per axis
  range_sigma: 0.05                  # m, UWB-like ranging
  velocity_sigma: 0.05               # m/s per component
  attitude_sigma_deg: 1.0            # relative attitude, per axis
  rate_hz: 50                        # relative measurements at a camera's rate, held in between
  latency_periods: 20                # 20 ms from capture to use
  dropout: 0.05                      # 5 % of the captures lost
  gyro: {sigma_deg_s: 0.1, bias_sigma_deg_s: 0.05}   # MEMS noise per 1 ms sample; bias after calibration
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
    - {name: rotation, t_start: 150.0, heading: {delta_deg: 90.0, duration: 30.0}}
thresholds:                          # the bound stated for these sensors (scenarios/README.md): the gyros'
  max_bearing_error: 1.0e-1          # biases hold the attitudes about (k_omega / k_q) (b_i - b_j) apart, and
  max_attitude_error: 5.0e-2         # the bearings are applied in those frames (measured: at most 5.5e-2 and
  final: {max_bearing_error: 1.0e-1, max_attitude_error: 5.0e-2}   # 3.3e-2, at the half-size square)
