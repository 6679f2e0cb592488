# Reactive obstacle avoidance of the swing leg (paper 4.5): LOLA walks a scripted straight
# pattern past a post that reaches 1 cm into the right foot's swing path. The pattern does
# not know the post; local control sees it in the environment model E and moves the swing
# foot around it at 1 kHz, back onto the planned foothold by touch-down.
# Margin (python experiments/walk.py --scenario diagrams/obstacle_avoidance.yaml
#   --scenario-text '{obstacles: [{name: post, center_m: [0.45, Y, 0.15],
#   size_m: [0.10, 0.10, 0.30]}]}'): with the avoidance the post is passed without contact
# from Y = -0.21 to -0.19 (0 to 2 cm into the path: 26, 18 and 8 mm clearance), touched at
# 3 cm, hit at 4 cm; without it (local_control: {collision_avoidance: {obstacles: false}})
# the right toe hits it already at 0 cm, and the robot falls at 1 cm.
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
  # between the right foot's footholds at x = 0.15 and 0.75 m; its inner face at
  # y = -0.15 m, 1 cm inside the outer edge of the sole (y = -0.16 m)
  - name: post
    center_m: [0.45, -0.20, 0.15]
    size_m: [0.10, 0.10, 0.30]
    yaw_deg: 0.0
local_control:
  parallel: true
