# The SUMO ROS 2 scenario (issue 13): the 2x2 traffic grid of config/sumo.yaml served by the same executables as
# Bipedal. Paths are relative to this file. Every node reads its block (and the shared ones) from here; any
# field can be overridden per node with ROS parameters (--ros-args -p name:=value).
#   f2c launch config/sumo_ros.yaml --model M --policy P      (or: f2c launch --scenario sumo ...)
scenario: sumo                        # the name: the belief's header.frame_id
views: sumo.yaml                      # view spec: 4 junction views of 21 floats, cut from the flat 84-float
                                      # observation by their indices; the simulator (env) and the action
                                      # (action_nvec [4, 4, 4, 4], action_dim 16 one-hots)
model: ../models/sumo_f2c.pt          # MV-SSM checkpoint for the belief node (4 views, action_dim 16)
policy: ../models/sumo_latent_ppo.zip # latent policy for the policy node: SB3 PPO, Box(latent) -> MultiDiscrete([4, 4, 4, 4])
tick_hz: 0.2                          # simulator steps per second of SIM time: one env step = 5 simulated seconds,
                                      # so /clock at tick t is t * 5 s

action:                               # the action message on topics.action (sensor_msgs/JointState, stamped with
                                      # the tick it answers): name = these junction ids (the env's action order),
                                      # effort = the next green phase of each junction, the phase index 0-3 as a
                                      # float (exact in float64). The policy node (or a belief node hosting the
                                      # policy) publishes it; the simulator rejects (and counts) a value that is
                                      # not an integer in [0, 4); the belief node feeds the model a_{t-1} as the
                                      # 4 concatenated one-hots (16 floats, f2c_core.actions.ActionEncoding)
  names: ["1", "2", "5", "6"]         # strings: JointState names (quoted, or YAML reads numbers)

sim:                                  # sim_bridges: runs the SUMO grid (libsumo, one simulation per process) and is the clock
  module: sim_bridges.sumo.node       # the simulator node f2c launch starts (python -m MODULE; f2c-sim-sumo)
  mode: lockstep                      # lockstep: step t+1 only once the action for tick t arrived (or timeout)
                                      # free: step at tick_hz * real_time_factor in wall time, latest action
  real_time_factor: 25.0              # free mode only: 25 simulated seconds per wall second, a tick every 0.2 s
  action_timeout_s: 2.0               # lockstep: wall seconds to wait for the action, then hold the last one
  seed: 0                             # episode k is reset with seed + k (SUMO --seed)
  episodes: 0                         # stop after this many episodes (0 = run until stopped)
  max_episode_steps: 720              # 3600 simulated seconds

belief:                               # f2c_ros belief node
  window_s: 1.0                       # a view is present at tick t if a message with stamp in (t - window, t]
                                      # arrived (sim time); below one tick (5 s) only the tick's own message counts
  wait_s: 0.5                         # lockstep: wall seconds to wait for missing views of tick t before fusing
                                      # (a dead sensor costs this once, then it is masked without waiting)
  max_future_s: 0.005                 # stamps further ahead of the sim clock are rejected as "from the future"
  diagnostics_hz: 1.0                 # /diagnostics publication rate (wall time)

# QoS of these topics (fixed in code, f2c_ros/scenario.py qos_profile/episode_qos): observation, reward, belief,
# action, skipped: reliable, keep-last 100, volatile; episode: the same + transient-local (a late joiner gets
# the current episode); clock: published reliable keep-last 10, subscribed best-effort; diagnostics: reliable
# keep-last 10. Sensor topics take their sensor's `qos` below.
topics:
  clock: /clock                                  # rosgraph_msgs/Clock, published by the simulator
  observation: /f2c/sim/observation              # sensor_msgs/JointState, position = the full 84-float
                                                 # observation (junctions 1, 2, 5, 6), header.stamp = tick time;
                                                 # ground truth that the sensor nodes read (never the belief node)
  episode: /f2c/sim/episode                      # f2c_msgs/EpisodeEvent: kind START/END, episode index; at END
                                                 # episode_return and steps (the episode's length)
  reward: /f2c/sim/reward                        # geometry_msgs/Vector3Stamped: x reward (min over the junctions of
                                                 # 1 / waiting time, in (0, 1]), y return so far, z 1 at episode end
  belief: /f2c/belief                            # f2c_msgs/Belief: header.stamp = tick time, frame_id = sumo; tick,
                                                 # episode, mean (float32), variance (float64), views, fused
  action: /f2c/action                            # sensor_msgs/JointState: name 1 2 5 6, effort = phases (see action)
  diagnostics: /diagnostics                      # diagnostic_msgs/DiagnosticArray, one status per view
  skipped: /f2c/sensors/skipped                  # std_msgs/Header, stamp = a tick, frame_id = a view: that view's
                                                 # sensor sends nothing stamped with that tick (missing-view
                                                 # pattern, dropout, decimation)

sensors:                              # one process per junction: f2c-sensor --ros-args -p view:=junction_1
  # type f2c_msgs/msg/ViewState: header (stamp = the tick, frame_id = the view), names = the 21 labels below,
  # data = the junction's 21 floats (sim_bridges/sumo/env.py): the green phase one-hot (phase_0..phase_3), the
  # phase duration in [0, 1], then per incoming lane (SUMO-RL's traffic-signal lanes, in its order; checked
  # against libsumo's controlled lanes by tests/test_sumo_scenario.py) the vehicle density (density_<lane>) and
  # the stopped-vehicle density (queue_<lane>)
  junction_1:
    topic: /f2c/sensors/junction_1
    type: f2c_msgs/msg/ViewState
    names: [phase_0, phase_1, phase_2, phase_3, phase_duration,
            density_-v11_0, density_-v11_1, density_h12_0, density_h12_1,
            density_v12_0, density_v12_1, density_-h11_0, density_-h11_1,
            queue_-v11_0, queue_-v11_1, queue_h12_0, queue_h12_1,
            queue_v12_0, queue_v12_1, queue_-h11_0, queue_-h11_1]
  junction_2:
    topic: /f2c/sensors/junction_2
    type: f2c_msgs/msg/ViewState
    names: [phase_0, phase_1, phase_2, phase_3, phase_duration,
            density_-v21_0, density_-v21_1, density_h13_0, density_h13_1,
            density_v22_0, density_v22_1, density_-h12_0, density_-h12_1,
            queue_-v21_0, queue_-v21_1, queue_h13_0, queue_h13_1,
            queue_v22_0, queue_v22_1, queue_-h12_0, queue_-h12_1]
  junction_5:
    topic: /f2c/sensors/junction_5
    type: f2c_msgs/msg/ViewState
    names: [phase_0, phase_1, phase_2, phase_3, phase_duration,
            density_-v12_0, density_-v12_1, density_h22_0, density_h22_1,
            density_v13_0, density_v13_1, density_-h21_0, density_-h21_1,
            queue_-v12_0, queue_-v12_1, queue_h22_0, queue_h22_1,
            queue_v13_0, queue_v13_1, queue_-h21_0, queue_-h21_1]
  junction_6:
    topic: /f2c/sensors/junction_6
    type: f2c_msgs/msg/ViewState
    names: [phase_0, phase_1, phase_2, phase_3, phase_duration,
            density_-v22_0, density_-v22_1, density_h23_0, density_h23_1,
            density_v23_0, density_v23_1, density_-h22_0, density_-h22_1,
            queue_-v22_0, queue_-v22_1, queue_h23_0, queue_h23_1,
            queue_v23_0, queue_v23_1, queue_-h22_0, queue_-h22_1]
  # per-sensor options (defaults): rate_hz: tick_hz (publish every tick), noise_std: 0.0 (Gaussian, raw
  # units), dropout: 0.0 (probability a tick's message is not sent), latency_s: 0.0 (sim-time delay),
  # qos: sensor_data (best effort, keep last 5) | reliable (keep last 100)
