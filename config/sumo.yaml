# SUMO 2x2 traffic grid scenario: the paper's 4 junction views (Fuse2Control section 5.2, appendix D.2).
# Loaded by f2c_core.views.load_views_file (the views, the action) and sim_bridges.sumo.env (the simulator).
#
# Top-level fields (as in bipedal.yaml):
#   env                gymnasium id of the simulator (sim_bridges.sumo.env registers it: SUMO-RL's 2x2 grid
#                      through libsumo, one agent setting the 4 junctions' phases, the paper's reward)
#   action_nvec        the multi-discrete action: the next green phase (0-3) of junctions 1, 2, 5, 6
#   action_dim         size of the action as the model sees a_{t-1}: the 4 one-hots concatenated (16)
#   max_episode_steps  steps per episode: 3600 simulated seconds at 5 s per step
#   views              one per junction, in the order of the flat 84-float observation; each junction's
#                      21 numbers: green phase one-hot (4), phase duration in [0, 1] (1), vehicle density
#                      per incoming lane (8), stopped-vehicle density per incoming lane (8)
env: sim_bridges.sumo.env:F2C/SumoGrid2x2-v0   # "module:id": gym.make imports the module, which registers the id
action_nvec: [4, 4, 4, 4]
action_dim: 16
max_episode_steps: 720
views:
  - {name: junction_1, kind: real, size: 21, indices: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]}
  - {name: junction_2, kind: real, size: 21, indices: [21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41]}
  - {name: junction_5, kind: real, size: 21, indices: [42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62]}
  - {name: junction_6, kind: real, size: 21, indices: [63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74, 75, 76, 77, 78, 79, 80, 81, 82, 83]}
