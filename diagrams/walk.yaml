# LOLA walking on flat ground.
# Every field is optional; the defaults live in lola/diagram.py (Scenario).
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
walk:
  pattern: straight
  steps: 20
  step_length_m: 0.30
  step_time_s: 0.8
  double_support_ratio: 0.2
  com_height_m: 0.9
  swing_height_m: 0.05
  # toe-down pitch of the swing foot at the apex (0 = flat): with flat feet the swing
  # ankle reaches its flexion limit at 0.30 m steps (experiments/nullspace_terms.py)
  swing_pitch_deg: 8.0
imu:
  rate_hz: 1000.0
  orientation_noise_std_rad: 0.0
  latency_s: 0.0
local_control:
  # Compute each control cycle on a worker thread while the plant steps (bit-identical to
  # false, which computes it in the discrete update; docs/performance.md).
  parallel: true
