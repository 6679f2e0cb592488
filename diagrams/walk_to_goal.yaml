# LOLA walks to a goal 4 m ahead among obstacles it cannot step over (paper 4.1, 4.3): the
# OMPL global path goes around them, the A* step planner plans 6 steps ahead at every step
# from where the feet landed, and the robot stops standing at the goal.
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
walk:
  pattern: goal
  goal_xy_m: [4.0, 0.0]
  goal_yaw_deg: 0.0
  step_time_s: 0.8
  double_support_ratio: 0.2
  com_height_m: 0.9
  swing_height_m: 0.05
  # toe-down pitch of the swing foot at the apex, as in walk.yaml
  swing_pitch_deg: 8.0
obstacles:
  # 0.8 m tall, across the straight line to the goal
  - name: block
    center_m: [1.5, 0.05, 0.4]
    size_m: [0.4, 0.5, 0.8]
    yaw_deg: 0.0
cylinders:
  # beside the way back to the straight line
  - name: post
    center_m: [2.9, 0.45, 0.5]
    radius_m: 0.15
    height_m: 1.0
