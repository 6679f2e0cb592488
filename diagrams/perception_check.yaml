# The vision system's check (paper 4.2; python experiments/perception_check.py): LOLA stands
# (or, with --walk, walks 4 steps) before six obstacles and a platform, which it knows only
# through its head camera (perception: {source: vision}). A box moves 0.35 m sideways while
# it looks. The check compares each frame's environment model with this file's geometry.
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
simulation_time_s: 2.0
perception:
  source: vision
walk:
  # standing: the steps start after the run (--walk starts them at 0.5 s)
  pattern: straight
  steps: 4
  start_delay_s: 100.0
  step_length_m: 0.20
  step_time_s: 0.8
  double_support_ratio: 0.2
  com_height_m: 0.9
  swing_height_m: 0.05
  swing_pitch_deg: 8.0
obstacles:
  - name: bar
    center_m: [1.25, 0.0, 0.06]
    size_m: [0.05, 0.8, 0.12]
    yaw_deg: 0.0
  - name: low_box
    center_m: [1.55, 0.75, 0.075]
    size_m: [0.25, 0.25, 0.15]
    yaw_deg: 15.0
  - name: crate
    center_m: [2.5, -0.85, 0.3]
    size_m: [0.5, 0.4, 0.6]
    yaw_deg: 10.0
  - name: block
    center_m: [3.2, 0.9, 0.4]
    size_m: [0.4, 0.4, 0.8]
    yaw_deg: 20.0
  - name: mover
    center_m: [2.8, 0.1, 0.2]
    size_m: [0.3, 0.3, 0.4]
    yaw_deg: 0.0
    moves:
      - time_s: 0.6
        center_m: [2.8, 0.45, 0.2]
        duration_s: 0.8
cylinders:
  - name: post
    center_m: [3.4, -0.3, 0.5]
    radius_m: 0.12
    height_m: 1.0
platforms:
  - name: step
    center_m: [1.95, 0.0, 0.05]
    size_m: [0.6, 0.8, 0.1]
    yaw_deg: 0.0
local_control:
  parallel: true
