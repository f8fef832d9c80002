# An 8-agent unit cube: 12 edges plus one diagonal on each face, leaders 1 and 2, with acquisition, scaling, a climb and a 60 degree turn.
# The targets are the shape's vertices; bearings are derived from them. Format: scenarios/README.md.
# Not from the paper: the shape, the graph, the leaders, the schedule, the +-1 m spread, the seed,
# the rates, the thresholds and the diagonal inertia (a physically possible one, unlike Table 1's)
# are this project's choices; only the gains (and the mass, which the double-integrator model
# does not use) are Table 1's.
format_version: 1
name: cube
description: >
  An 8-agent unit cube: 12 edges plus one diagonal on each face, leaders 1 and 2, with acquisition, scaling, a climb and a 60 degree turn.
seed: 7
duration: 160.0
rates: {control_hz: 1000, integration_hz: 1000, log_hz: 50}
gains:
  formation: {kp: 0.5, kv: 2.0}
  attitude: {kq: 1.0, kw: 10.0}
defaults:
  mass: 0.80
  inertia: [[0.0082, 0.0, 0.0], [0.0, 0.0082, 0.0], [0.0, 0.0, 0.0149]]
  initial: {position_spread: 1.0}   # at rest, level, same heading
agents:
  - {id: 1, role: leader, target: [0.0, 0.0, 0.0]}
  - {id: 2, role: leader, target: [1.0, 0.0, 0.0]}
  - {id: 3, role: follower, target: [0.0, 1.0, 0.0]}
  - {id: 4, role: follower, target: [1.0, 1.0, 0.0]}
  - {id: 5, role: follower, target: [0.0, 0.0, 1.0]}
  - {id: 6, role: follower, target: [1.0, 0.0, 1.0]}
  - {id: 7, role: follower, target: [0.0, 1.0, 1.0]}
  - {id: 8, role: follower, target: [1.0, 1.0, 1.0]}
adjacency:
  edges:
    - [1, 2, 1.0]
    - [1, 3, 1.0]
    - [1, 4, 1.0]
    - [1, 5, 1.0]
    - [1, 6, 1.0]
    - [1, 7, 1.0]
    - [2, 4, 1.0]
    - [2, 6, 1.0]
    - [2, 8, 1.0]
    - [3, 4, 1.0]
    - [3, 7, 1.0]
    - [3, 8, 1.0]
    - [4, 8, 1.0]
    - [5, 6, 1.0]
    - [5, 7, 1.0]
    - [5, 8, 1.0]
    - [6, 8, 1.0]
    - [7, 8, 1.0]
schedule:
  base_velocity: [0.5, 0.0, 0.0]
  phases:
    - {name: acquisition, t_start: 0.0}
    - {name: scale_down, t_start: 40.0, scale: {to: 0.6, duration: 5.0}}
    - {name: climb, t_start: 70.0, altitude: {delta: -1.5, duration: 8.0}}
    - {name: rotation, t_start: 100.0, heading: {delta_deg: 60.0, duration: 20.0},
       max_bearing_error: 1.0e-2}
thresholds:
  max_bearing_error: 1.0e-3
  max_attitude_error: 1.0e-2
  final: {max_bearing_error: 1.0e-2, max_attitude_error: 1.0e-2}
