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
  # there); with it this run also recovers (0.137 rad, clearance 17.4 mm), but the first
  # modified step (0.095 m) no longer reaches the box's boundary and three feet touch
  # down early before and after the push
  swing_pitch_deg: 0.0
push:
  # Large enough that --adaptation off falls (it survives 22 N s); with the box, projected,
  # penalty and exact recover 23 N s and fall at 24 N s (measured 2026-12-16).
  impulse_Ns: 23.0
  duration_s: 0.1
  time_s: 5.0
  direction_deg: 0.0
obstacles:
  - name: box
    center_m: [0.33, 0.12, 0.10]
    size_m: [0.08, 0.20, 0.20]
    yaw_deg: 0.0
robust:
  enabled: true
  adaptation:
    mode: projected
    rate_hz: 100.0
    # x only. With y on ([-0.15, 0.15], the code's default) sideways pushes up to 32 N s
    # are recovered (x only: 19.5) and every mode still recovers this scenario, but with
    # IMU noise (--imu-noise 0.002) it fell with 3 of 5 noise seeds (x only: none). With y
    # on and a 2 cm dead band on y (delta_L_dead_band_m: [0.0, 0.02]) all 5 seeds recover
    # and 32 N s sideways too, but a 25 N s forward push falls (x only: 26 recovers).
    # See README, "Lateral modification".
    delta_L_y_limits_m: [0.0, 0.0]
local_control:
  contact_force_control:
    # The swing foot lands flat on the tilted robot (pitch part only; the roll part made
    # the lateral motion diverge).
    landing_compensation: true
    landing_compensation_axes: [0.0, 1.0]
