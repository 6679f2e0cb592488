# Experiment 2 of the paper (7.3, Fig. 22/23): LOLA walks to a goal 5 m ahead among obstacles
# it knows from the environment model E: boxes of several heights and a cylinder to walk
# around, a low bar across the way to step over, a platform to step onto and off, and it is
# pushed on the way (experiments/walk_among_obstacles.py). What the robot does with it now,
# short of the experiment's goal: docs/planning.md, "Experiment 2".
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
walk:
  pattern: goal
  goal_xy_m: [5.0, 0.0]
  goal_yaw_deg: 0.0
  step_time_s: 0.8
  double_support_ratio: 0.2
  com_height_m: 0.9
  swing_height_m: 0.05
  # toe-down pitch of the swing foot at the apex, as in walk.yaml
  swing_pitch_deg: 8.0
# three pushes on the upper body: forward in front of the bar, sideways (left) before the
# platform, backward after it
push: {impulse_Ns: 15.0, duration_s: 0.1, time_s: 3.3, direction_deg: 0.0}
pushes:
  - {impulse_Ns: 12.0, duration_s: 0.1, time_s: 9.5, direction_deg: 90.0}
  - {impulse_Ns: 15.0, duration_s: 0.1, time_s: 17.5, direction_deg: 180.0}
robust:
  enabled: true
  adaptation:
    mode: projected
    rate_hz: 100.0
    delta_L_y_limits_m: [0.0, 0.0]
obstacles:
  # across the way: 0.12 m high, 1.6 m wide
  - {name: bar, center_m: [1.0, 0.0, 0.06], size_m: [0.05, 1.6, 0.12], yaw_deg: 0.0}
  - {name: block, center_m: [1.7, 0.95, 0.4], size_m: [0.4, 0.4, 0.8], yaw_deg: 20.0}
  - {name: crate, center_m: [3.9, -0.75, 0.3], size_m: [0.5, 0.4, 0.6], yaw_deg: 0.0}
  - {name: pillar, center_m: [4.2, 0.85, 0.25], size_m: [0.3, 0.3, 0.5], yaw_deg: 0.0}
  - {name: low_box, center_m: [3.8, 0.3, 0.04], size_m: [0.25, 0.25, 0.08], yaw_deg: 15.0}
cylinders:
  - {name: post, center_m: [1.3, -0.9, 0.5], radius_m: 0.15, height_m: 1.0}
platforms:
  # 0.10 m high, 0.9 m long: up at x = 2.05 m, down at x = 2.95 m
  - {name: step, center_m: [2.5, 0.0, 0.05], size_m: [0.9, 1.4, 0.1], yaw_deg: 0.0}
