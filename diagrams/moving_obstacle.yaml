# Reactive obstacle avoidance against an obstacle that moves (paper 4.5): LOLA walks a
# scripted straight pattern; a post standing clear of the right foot's path moves 1 cm
# into its swing path after the step past it has been planned and has started. Local control
# sees the post where it is now in the environment model E and moves the swing foot around
# it at 1 kHz, back onto the planned foothold by touch-down. Without the avoidance
# (local_control: {collision_avoidance: {obstacles: false}}) the right toe hits it.
# Margin (python experiments/walk.py --scenario diagrams/moving_obstacle.yaml
#   --scenario-text '{obstacles: [{name: post, center_m: [0.45, -0.30, 0.15],
#   size_m: [0.10, 0.10, 0.30], moves: [{time_s: T, center_m: [0.45, Y, 0.15],
#   duration_s: 0.25}]}]}'): with the avoidance, for T = 2.7 s, no contact from Y = -0.21
# to -0.19 (0 to 2 cm into the path: 22, 15 and 8 mm clearance), touching (0.2 mm) at 3 cm;
# for Y = -0.20, 18 mm at T = 2.6 s and 16 mm at 2.8 s; without it the right toe hits the
# post already at 0 cm (2.4 mm deep) and at 1 cm (6.6 mm) the robot falls.
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
walk:
  pattern: straight
  steps: 4
  step_length_m: 0.30
  step_time_s: 0.8
  double_support_ratio: 0.2
  com_height_m: 0.9
  swing_height_m: 0.05
  # toe-down pitch of the swing foot at the apex, as in walk.yaml
  swing_pitch_deg: 8.0
obstacles:
  # first 9 cm outside the right sole's outer edge (y = -0.16 m); the right foot's step
  # from x = 0.15 to 0.75 m starts at 2.6 s and lifts off at 2.76 s; the post moves in
  # from 2.7 s to 2.95 s, its inner face then at y = -0.15 m (1 cm inside the edge)
  - name: post
    center_m: [0.45, -0.30, 0.15]
    size_m: [0.10, 0.10, 0.30]
    yaw_deg: 0.0
    moves:
      - time_s: 2.7
        center_m: [0.45, -0.20, 0.15]
        duration_s: 0.25
local_control:
  parallel: true
