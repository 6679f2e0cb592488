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
  # projected recovers 24.5 to 26 N s with this box (docs/results.md).
  impulse_Ns: 25.0
  duration_s: 0.1
  time_s: 5.0
  direction_deg: 0.0
obstacles:
  # its front face 0.28 m ahead of the feet's centre: it limits the first modified step
  # (left) to 0.09 m (docs/results.md)
  - name: box
    center_m: [0.32, 0.12, 0.10]
    size_m: [0.08, 0.20, 0.20]
    yaw_deg: 0.0
robust:
  enabled: true
  adaptation:
    mode: projected
    rate_hz: 100.0
    # x only: the footholds move forward and backward. Lateral modification is an option
    # (delta_L_y_limits_m: [-0.15, 0.15] with delta_L_dead_band_m: [0.0, 0.04]); it
    # optimises both directions, so each adaptation call costs more (docs/results.md,
    # "Lateral modification").
    delta_L_y_limits_m: [0.0, 0.0]
local_control:
  contact_force_control:
    # The swing foot lands flat on the tilted robot (pitch part only; the roll part made
    # the lateral motion diverge).
    landing_compensation: true
    landing_compensation_axes: [0.0, 1.0]
