# Metaworld with three cameras: the paper's 3 third-person camera views (Fuse2Control section 5.3, appendix D.3).
# Loaded by f2c_core.views.load_views_file (the views, the action) and sim_bridges.metaworld.env (the simulator).
#
# Top-level fields (as in bipedal.yaml):
#   env                gymnasium id of the simulator (sim_bridges.metaworld.env registers it: one Metaworld v3 task,
#                      drawer-close-v3 unless make_multiview_env(env_kwargs={"task": ...}) names another of the
#                      paper's 8, rendered offscreen by MuJoCo; reset(seed=s) picks configuration s % 50)
#   action_dim         Metaworld's action: hand displacement x, y, z and the gripper effort (+1 closes), in [-1, 1]
#   max_episode_steps  steps per episode: Metaworld's max_path_length
#   views              one per camera: the upright [3, 84, 84] uint8 image (channels first) of the Metaworld
#                      scene cameras corner, corner2, corner3 (MuJoCo renders all three upside down; the env
#                      rotates them by 180 degrees). Image views have no `indices`: the simulator's observation is
#                      already a Dict of views, which the multi-view wrappers pass through. Its `gripper` entry
#                      (the finger opening in [0, 1], paper D.3: concatenated to the latent for the policy) is
#                      no view: it passes every wrapper untouched and never goes missing.
env: sim_bridges.metaworld.env:F2C/MetaworldCameras-v0   # "module:id": gym.make imports the module, which registers the id
action_dim: 4
max_episode_steps: 500
views:
  - {name: cam_corner, kind: image, shape: [3, 84, 84]}
  - {name: cam_corner2, kind: image, shape: [3, 84, 84]}
  - {name: cam_corner3, kind: image, shape: [3, 84, 84]}
