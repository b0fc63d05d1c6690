# The Metaworld ROS 2 scenario (issue 14): one Metaworld v3 task seen by three cameras (config/metaworld.yaml),
# served by the same executables as Bipedal and SUMO. Paths are relative to this file. Every node reads its block
# (and the shared ones) from here; any field can be overridden per node with ROS parameters (--ros-args -p
# name:=value); the task is the simulator node's own parameter (task:=hammer-v3; default drawer-close-v3).
#   f2c launch --scenario metaworld --model M --policy P [--sim-param task:=hammer-v3]
scenario: metaworld                   # the name: the belief's header.frame_id
views: metaworld.yaml                 # view spec: 3 image views cam_corner, cam_corner2, cam_corner3 (uint8
                                      # [3, 84, 84], channels first, upright); the simulator (env, whose Dict
                                      # observation holds the views and the gripper state) and the action (4 floats)
model: ../models/metaworld_f2c.pt     # MV-SSM checkpoint for the belief node (3 image views, action_dim 4; not
                                      # trained yet: pass your own with --model)
policy: ../models/metaworld_latent_ppo.zip  # latent policy for the policy node: SB3 PPO, Box(latent) -> Box(4)
                                      # (not trained yet: pass your own with --policy)
tick_hz: 80.0                         # simulator steps per second of SIM time: one env step = Metaworld's frame_skip
                                      # 5 x MuJoCo's 2.5 ms timestep = 12.5 ms (env.unwrapped.sim.dt), so /clock at
                                      # tick t is t / 80 s

action:                               # the action message on topics.action (sensor_msgs/JointState, stamped with
                                      # the tick it answers): name = these, effort = Metaworld's action in [-1, 1]:
                                      # the hand's displacement x, y, z and the gripper effort (+1 closes)
  names: [hand_x, hand_y, hand_z, grip]

sim:                                  # sim_bridges: runs the Metaworld task (MuJoCo, cameras rendered offscreen on
                                      # the CPU: EGL/llvmpipe, ~10 ms per 84 x 84 frame here) and is the clock
  module: sim_bridges.metaworld.node  # the simulator node f2c launch starts (python -m MODULE; f2c-sim-metaworld):
                                      # the generic node + the `task` parameter (a v3 env name or a paper task)
  mode: lockstep                      # lockstep: step t+1 only once the action for tick t arrived (or timeout)
                                      # free: step at tick_hz * real_time_factor in wall time, latest action
  real_time_factor: 0.25              # free mode only: 20 ticks per wall second (80 Hz of sim time cannot be
                                      # rendered in real time on a CPU: 3 frames + physics take 30-60 ms here)
  action_timeout_s: 5.0               # lockstep: wall seconds to wait for the action, then hold the last one
                                      # (generous: on a loaded CPU a tick's frames, the belief's 3 image encoders
                                      # and the policy can take a few hundred ms; above belief.wait_s, so a dead
                                      # camera costs the belief's wait, not a held action)
  seed: 0                             # episode k is reset with seed + k (configuration (seed + k) % 50 of the
                                      # task's 50 MT1 configurations)
  episodes: 0                         # stop after this many episodes (0 = run until stopped)
  max_episode_steps: 500              # Metaworld's max_path_length (nothing terminates: episodes are truncated)

belief:                               # f2c_ros belief node (a model with image views runs MVSSM.step in torch,
                                      # f2c_ros.belief_core.TorchBeliefFilter, fed the uint8 frames)
  window_s: 0.01                      # a view is present at tick t if a message with stamp in (t - window, t]
                                      # arrived (sim time); below one tick (12.5 ms) only the tick's own frame
                                      # counts
  wait_s: 1.0                         # lockstep: wall seconds to wait for missing views of tick t before fusing
                                      # (a dead camera costs this once, then it is masked without waiting)
  max_future_s: 0.005                 # stamps further ahead of the sim clock are rejected as "from the future"
  diagnostics_hz: 1.0                 # /diagnostics publication rate (wall time)

# QoS of these topics (fixed in code, f2c_ros/scenario.py qos_profile/episode_qos): observation, camera/<view>,
# reward, belief, action, skipped: reliable, keep-last 100, volatile; episode: the same + transient-local (a late
# joiner gets the current episode); clock: published reliable keep-last 10, subscribed best-effort; diagnostics:
# reliable keep-last 10. Sensor topics take their sensor's `qos` below.
topics:
  clock: /clock                                  # rosgraph_msgs/Clock, published by the simulator
  camera: /f2c/sim/camera                        # prefix of the ground-truth frames: /f2c/sim/camera/<view>,
                                                 # sensor_msgs/Image (as the sensors below: rgb8 84 x 84, step 252,
                                                 # header.stamp = tick time, frame_id = the view), published by the
                                                 # simulator; that view's camera sensor reads it (an image cannot
                                                 # travel in the flat observation)
  observation: /f2c/sim/observation              # sensor_msgs/JointState, position = the rest of the simulator's
                                                 # observation: the gripper opening (1 float in [0, 1]), header.stamp
                                                 # = tick time (no view reads it; the gripper state is no view)
  episode: /f2c/sim/episode                      # f2c_msgs/EpisodeEvent: kind START/END, episode index; at END
                                                 # episode_return and steps (the episode's length)
  reward: /f2c/sim/reward                        # geometry_msgs/Vector3Stamped: x reward (Metaworld's, in [0, 10]),
                                                 # y return so far, z 1 at episode end
  belief: /f2c/belief                            # f2c_msgs/Belief: header.stamp = tick time, frame_id = metaworld;
                                                 # tick, episode, mean (float32), variance (float64), views, fused
  action: /f2c/action                            # sensor_msgs/JointState: name hand_x hand_y hand_z grip, effort =
                                                 # the action (see action)
  diagnostics: /diagnostics                      # diagnostic_msgs/DiagnosticArray, one status per view
  skipped: /f2c/sensors/skipped                  # std_msgs/Header, stamp = a tick, frame_id = a view: that view's
                                                 # sensor sends nothing stamped with that tick (missing-view
                                                 # pattern, dropout, decimation)

sensors:                              # one camera process per view: f2c-sensor --ros-args -p view:=cam_corner
  # type sensor_msgs/msg/Image, field = the encoding (rgb8: the default for 3 channels): height 84, width 84,
  # step 252 (3 x 84, rows not padded), is_bigendian 0, data = the view [3, 84, 84] transposed to HWC (21,168
  # bytes), header.stamp = the tick, frame_id = the view. Readers refuse and count another encoding, another
  # height/width or a step shorter than a row (wrong_size) and data that is not step x height bytes
  # (wrong_length); f2c_ros/wire/codecs/image.py. noise_std is in pixel levels (added, rounded, clipped to
  # 0..255). qos reliable: at 3 x 21 KB per tick a lost frame would mask a camera; the recorder (f2c record, reliable
  # keep-last 1000) keeps every frame
  cam_corner:  {topic: /f2c/sensors/cam_corner,  type: sensor_msgs/msg/Image, qos: reliable}
  cam_corner2: {topic: /f2c/sensors/cam_corner2, type: sensor_msgs/msg/Image, qos: reliable}
  cam_corner3: {topic: /f2c/sensors/cam_corner3, type: sensor_msgs/msg/Image, qos: reliable}
  # per-sensor options (defaults): rate_hz: tick_hz (publish every tick), noise_std: 0.0 (Gaussian, pixel
  # levels), dropout: 0.0 (probability a tick's message is not sent), latency_s: 0.0 (sim-time delay),
  # qos: sensor_data (best effort, keep last 5) | reliable (keep last 100)
