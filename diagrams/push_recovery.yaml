# Push recovery among obstacles (paper 7.2 and experiment 1 of 7.3, Fig. 14-21).
# LOLA walks in place; a box stands close in front of its left foot; a push in the walking
# direction comes at t = 5 s. The box limits the first modified step (left), the next step
# (right) makes the large modification.
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
walk:
  pattern: in_place
  steps: 14
  step_time_s: 0.8
  double_support_ratio: 0.2
  com_height_m: 0.9
  swing_height_m: 0.05
  # flat swing feet: walking in place does not need walk.yaml's toe-down pitch (8 deg
  # there)
  swing_pitch_deg: 0.0
push:
  # Large enough that --adaptation off falls (it survives 22 N s); see README, "Status".
  impulse_Ns: 23.0
  duration_s: 0.1
  time_s: 5.0
  direction_deg: 0.0
obstacles:
  # its front face 0.25 m ahead of the feet's centre: it limits the first modified step
  # (left) to 0.06 m of the 0.072 m it asks for at 23 N s
  - name: box
    center_m: [0.29, 0.12, 0.10]
    size_m: [0.08, 0.20, 0.20]
    yaw_deg: 0.0
robust:
  enabled: true
  adaptation:
    mode: projected
    rate_hz: 100.0
    # x and y (paper 5.3). A lateral modification below 4 cm is not made: without the band
    # the y optimum follows IMU noise (--imu-noise 0.002), and with a 2 cm band noise seeds
    # 0 and 1 fell. With 4 cm the box run, noise seeds 0-2 and 34.75 N s sideways recover
    # (x only: 22 N s sideways), forward and backward 25.75 N s (x only: 23 and 26).
    # Measured in session 13: README, "Status"; docs/history.md, "Lateral modification".
    delta_L_y_limits_m: [-0.15, 0.15]
    delta_L_dead_band_m: [0.0, 0.04]
local_control:
  contact_force_control:
    # The swing foot lands flat on the tilted robot (pitch part only; the roll part made
    # the lateral motion diverge).
    landing_compensation: true
    landing_compensation_axes: [0.0, 1.0]
