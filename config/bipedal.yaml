# BipedalWalker-v3 scenario: the paper's 5 views (Fuse2Control section 5.1, appendix D.1).
# Loaded by f2c_core.views.load_views (reads `views:`) and sim_bridges.bipedal.env.load_scenario
# (reads everything).
#
# Top-level fields:
#   env                gymnasium id of the simulator
#   action_dim         size of the continuous action (hip1, knee1, hip2, knee2 motor torques in [-1, 1])
#   max_episode_steps  the env's own step limit (gymnasium registers 1600); missing-view masks are drawn
#                      for this many steps per episode
#   views              one entry per sensor view, in the order the model, masks and patterns use:
#     name     unique view name (topics, checkpoints, `fixed:NAME` missing-view patterns)
#     kind     real (Gaussian decoder, standardised with train-set mean/std) or binary (Bernoulli decoder)
#     indices  entries of the flat 24-float BipedalWalker-v3 observation that form the view
#              (0 hull angle, 1 hull angular velocity, 2 vel x, 3 vel y, 4 hip1 angle, 5 hip1 speed,
#               6 knee1 angle, 7 knee1 speed, 8 leg1 contact, 9 hip2 angle, 10 hip2 speed,
#               11 knee2 angle, 12 knee2 speed, 13 leg2 contact, 14-23 lidar); the five views below split
#              it as the paper's reference implementation does
#     size     number of floats (must equal the number of indices)
env: BipedalWalker-v3
action_dim: 4
max_episode_steps: 1600
views:
  - {name: angles, kind: real, size: 5, indices: [0, 4, 6, 9, 11]}
  - {name: angular_speeds, kind: real, size: 5, indices: [1, 5, 7, 10, 12]}
  - {name: hull_velocity, kind: real, size: 2, indices: [2, 3]}
  - {name: contacts, kind: binary, size: 2, indices: [8, 13]}
  - {name: lidar, kind: real, size: 10, indices: [14, 15, 16, 17, 18, 19, 20, 21, 22, 23]}
