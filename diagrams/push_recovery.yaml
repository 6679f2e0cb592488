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
  # Large enough that --adaptation off falls (it survives 24 N s and falls at 24.5);
  # projected recovers 24.5 to 26 N s with this box; see README, "Status".
  impulse_Ns: 25.0
  duration_s: 0.1
  time_s: 5.0
  direction_deg: 0.0
obstacles:
  # its front face 0.28 m ahead of the feet's centre: it limits the first modified step
  # (left) to 0.09 m of the 0.125 m it asks for at 25 N s (with the box 1 cm closer a
  # 24.5 N s push made the left foot graze the footprint at lift-off, 1.7 mm, and 25.5
  # N s fell)
  - name: box
    center_m: [0.32, 0.12, 0.10]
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
    # Measured on the softer joints of session 7: docs/history.md, "Lateral modification".
    # Session 12 (stiff joints, observer without vertical corrections): y on with the dead
    # band recovers the box run and 32 N s sideways, but noise seeds 0 and 1 fall.
    # Session 13: with a 4 cm band (delta_L_y_limits_m: [-0.15, 0.15],
    # delta_L_dead_band_m: [0.0, 0.04]) all 3 noise seeds and the box run recover and the
    # sideways envelope grows from 22 to 34.75 N s, but Adapt, optimising both
    # directions, takes 482-487 / 1307-1377 us (avg / max; target 500 / 1200): README,
    # "Status".
    delta_L_y_limits_m: [0.0, 0.0]
local_control:
  contact_force_control:
    # The swing foot lands flat on the tilted robot (pitch part only; the roll part made
    # the lateral motion diverge).
    landing_compensation: true
    landing_compensation_axes: [0.0, 1.0]
