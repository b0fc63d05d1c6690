# The Bipedal ROS 2 scenario: which processes run, which topics they use, with which message types.
# Paths are relative to this file. Every node reads its block (and the shared ones) from here; any
# field can be overridden per node with ROS parameters (--ros-args -p name:=value).
scenario: bipedal
views: bipedal.yaml                  # view spec (names, kinds, indices into the simulator observation)
model: ../models/bipedal_f2c.pt      # MV-SSM checkpoint for the belief node
policy: ../models/bipedal_latent_ppo.zip  # latent policy for the policy node
tick_hz: 50.0                        # simulator steps per second of SIM time (BipedalWalker: 50 FPS)

action:                              # the action message on topics.action (sensor_msgs/JointState, stamped with the
                                     # tick it answers): name = these joints, effort = the motor commands in [-1, 1]
  names: [hip1, knee1, hip2, knee2]  # (the default when there is no action block)

sim:                                 # sim_bridges: runs BipedalWalker-v3 and is the clock
  module: sim_bridges.bipedal.node   # the simulator node f2c launch starts (python -m MODULE; f2c-sim). Default:
                                     # sim_bridges.sim_node, which runs any views YAML's gymnasium env
  mode: lockstep                     # lockstep: step t+1 only once the action for tick t arrived (or timeout)
                                     # free: step at tick_hz * real_time_factor in wall time, latest action
  real_time_factor: 1.0              # free mode only
  action_timeout_s: 0.5              # lockstep: wall seconds to wait for the action, then hold the last one
  seed: 0                            # episode k is reset with seed + k
  episodes: 0                        # stop after this many episodes (0 = run until stopped)
  max_episode_steps: 1600

belief:                              # f2c_ros belief node
  window_s: 0.015                    # a view is present at tick t if a message with stamp in (t - window, t]
                                     # arrived (sim time); otherwise it is masked for that tick. Below one tick
                                     # (0.02 s) only the tick's own message counts; raise it to accept sensors
                                     # with latency or a lower rate (their last message is then reused)
  wait_s: 0.05                       # lockstep: wall seconds to wait for missing views of tick t before fusing
  max_future_s: 0.005                # stamps further ahead of the sim clock are rejected as "from the future"
  diagnostics_hz: 1.0                # /diagnostics publication rate (wall time)
  # Late, faulty and missing sensors (all off by default; README "Late, faulty and missing sensors"):
  history_s: 0.0                     # re-filtering: a message arriving after its tick was fused, stamped within this
                                     # many seconds before the last tick's window, is fused into its tick and the
                                     # ticks since are filtered again before the next one (0 = rejected as late)
  gate_thresholds: {}                # consistency gating, view -> threshold: a present view whose statistic against
                                     # the tick's prior exceeds it is masked for that tick. For the shipped model
                                     # bench/bench_sensor_faults.py calibrated (2 x the 0.999 quantile over 5 healthy
                                     # episodes) lidar 25.1 (observation space) / 13.0 (latent space), e.g.
                                     # {lidar: 25.1}
  gate_space: observation            # latent: the view's posterior r^v against the prior r^0 (normalised
                                     # Mahalanobis); observation: its reading against the view decoded from the prior
                                     # mean (the innovation; catches crossed rays and noise the latent misses here)
  frozen_after_s: {}                 # view -> seconds: a reading bit-identical for this long is masked too (a frozen
                                     # driver), e.g. {lidar: 0.5}; only for views whose real readings never repeat
  fault_after_s: 1.0                 # a gated view inconsistent this long is reported faulty (/diagnostics ERROR)
  view_information: false            # publish each view's information (KL, nats) on topics.information every tick
  virtual_views: []                  # views whose reconstruction is published on topics.virtual/<view> when missing,
                                     # in the sensor's message type, e.g. [lidar]

# QoS of these topics (fixed in code, f2c_ros/scenario.py qos_profile/episode_qos): observation, reward, belief,
# action, skipped: reliable, keep-last 100, volatile; episode: the same + transient-local (a late joiner gets
# the current episode); clock: published reliable keep-last 10, subscribed best-effort (matches either kind of publisher);
# diagnostics: reliable keep-last 10. Sensor topics take their sensor's `qos` below.
topics:
  clock: /clock                                  # rosgraph_msgs/Clock, published by the simulator
  observation: /f2c/sim/observation              # sensor_msgs/JointState, position = the full 24-float
                                                 # observation, header.stamp = tick time; ground truth that
                                                 # the sensor nodes read (never the belief node)
  episode: /f2c/sim/episode                      # f2c_msgs/EpisodeEvent: kind START/END, episode index; at END
                                                 # episode_return and steps (the episode's length)
  reward: /f2c/sim/reward                        # geometry_msgs/Vector3Stamped: x reward, y return so far, z 1 at episode end
  belief: /f2c/belief                            # f2c_msgs/Belief: header.stamp = tick time, frame_id = the
                                                 # scenario name; tick, episode, mean (float32), variance
                                                 # (float64), views and fused (which views were fused)
  action: /f2c/action                            # sensor_msgs/JointState: name hip1 knee1 hip2 knee2,
                                                 # effort = motor commands in [-1, 1], header.stamp = the tick it answers
  diagnostics: /diagnostics                      # diagnostic_msgs/DiagnosticArray, one status per view
  skipped: /f2c/sensors/skipped                  # std_msgs/Header, stamp = a tick, frame_id = a view: that view's
                                                 # sensor sends nothing stamped with that tick (missing-view
                                                 # pattern, dropout, decimation); the header its message would
                                                 # have had. The belief node stops waiting for it at that tick
  virtual: /f2c/virtual                          # prefix of the virtual sensors (belief.virtual_views): view V's
                                                 # reconstruction on /f2c/virtual/V, in V's sensor's message type
  information: /f2c/belief/information           # f2c_msgs/ViewState (belief.view_information): names = the views,
                                                 # data = nats each fused view added to the tick's belief

sensors:                             # one process per view: f2c_ros sensor --ros-args -p view:=<name>
  # type: message type; field: where the view's floats live in it; names: JointState / ViewState names (or
  # Float32MultiArray labels)
  angles:         {topic: /f2c/sensors/angles,         type: sensor_msgs/msg/JointState,   field: position,
                   names: [hull, hip1, knee1, hip2, knee2]}
  angular_speeds: {topic: /f2c/sensors/angular_speeds, type: sensor_msgs/msg/JointState,   field: velocity,
                   names: [hull, hip1, knee1, hip2, knee2]}
  hull_velocity:  {topic: /f2c/sensors/hull_velocity,  type: geometry_msgs/msg/TwistStamped, field: linear.xy}
  contacts:       {topic: /f2c/sensors/contacts,       type: f2c_msgs/msg/ViewState, field: data,
                   names: [leg1, leg2]}          # f2c_msgs/ViewState: stamped like the others, frame_id = the view,
                                                 # names = leg1 leg2 (std_msgs/msg/Float32MultiArray, headerless and
                                                 # stamped on receipt by the belief node, remains supported)
  lidar:          {topic: /f2c/sensors/lidar,          type: sensor_msgs/msg/LaserScan,    field: ranges}
  # per-sensor options (defaults): rate_hz: tick_hz (publish every tick), noise_std: 0.0 (Gaussian, raw
  # units), dropout: 0.0 (probability a tick's message is not sent), latency_s: 0.0 (sim-time delay),
  # qos: sensor_data (best effort, keep last 5) | reliable (keep last 100)
