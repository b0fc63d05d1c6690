# The SUMO 2x2 traffic-grid protocol of Fuse2Control (paper section 5.2, appendix D.2, E.2, Table 3), run by the same
# stage commands as Bipedal with `--config config/sumo_protocol.yaml`:
#   python -m experiments.bipedal.protocol --config config/sumo_protocol.yaml --protocol machine
#   stage 1  collect   a PPO collection policy on complete views + complete-view trajectories (paper: SAC, 1M steps)
#   stage 2  pretrain  F2C, SLAC, SLAC+Dropout (drop rates 0.2 / 0.4 / 0.6, E.1.4), MVTCAE, CMC on RUN/data
#   stage 3  policy    PPO on each frozen latent (+ Vanilla-RL) with k = 0, 1, 2 views missing per step
#   stage 4  evaluate  returns at k = 0, 1, 2 (Fig. 5, 14) + reconstruction with every subset of views missing
#                      across whole held-out trajectories (Table 3)
# Every stage resumes: rerun the same command. Field meanings: config/bipedal_protocol.yaml (same sections).
#
# RL algorithm: the paper runs SAC with a relaxed categorical (temperature 0.1) over the 4 x 4 phases. SB3's SAC
# has no discrete actions; SB3's PPO takes the MultiDiscrete([4, 4, 4, 4]) action natively (one categorical per
# junction), so both stages 1 and 3 use SB3 PPO (algo sb3: the project's numpy PPO covers Box actions only), with
# Table 2's gamma 0.99, entropy coefficient 0.01, learning rate 3e-4 and 2 x 100 hidden units. libsumo runs one
# simulation per process: several envs run as SubprocVecEnv (vec_env subproc).
defaults:
  run_dir: runs/sumo_protocol
  views: config/sumo.yaml          # 4 junction views of 21 numbers, MultiDiscrete phases (one-hot a_{t-1})

  collect:
    timesteps: 1000000             # paper D.2 step 1: 1M
    n_envs: 2
    vec_env: subproc
    algo: sb3
    seed: 0
    checkpoint_every: 50000
    record_checkpoints: 6
    episodes_per_checkpoint: 4     # 720-step episodes
    log_training: true             # the collection policy's whole training run is data (as the paper's SAC buffer)
    max_episode_steps: null        # null = 720 (3600 s of SUMO at 5 s per step)
    ppo: {n_steps: 512, batch_size: 128, gamma: 0.99, ent_coef: 0.01, clip_range: 0.2, learning_rate: 3.0e-4}

  pretrain:
    methods: [f2c, slac, slac_dropout_02, slac_dropout, slac_dropout_06, mvtcae, cmc]
    seeds: [0, 1, 2]
    presets: [sumo]                # latent 84, 2 x 100 units, H = 10, LSTM prior (config/train.yaml)
    overrides: []                  # paper D.2: 50 epochs, no validation split used for selection (we keep 0.2)
    workers: 1
    threads: 1

  policy:
    methods: [f2c, slac, slac_dropout, mvtcae, cmc, vanilla]
    ks: [0, 1, 2]                  # views missing per step, drawn uniformly at every step (paper: 0, 1, 2)
    seeds: [0, 1, 2]
    workers: 1
    timesteps: 1000000             # paper: 1M SAC steps per policy
    n_envs: 2
    vec_env: subproc
    fused_adam: false
    algo: sb3
    checkpoint_every: 50000
    max_episode_steps: null
    use_variance: false
    val_fraction: 0.2
    threads: 1
    init_from: ""
    normalize_obs: true
    normalize_reward: true
    policy_kwargs: {net_arch: [100, 100]}   # Table 2: 2 hidden layers of 100 units
    ppo: {n_steps: 512, batch_size: 128, gae_lambda: 0.95, gamma: 0.99, n_epochs: 10, ent_coef: 0.01,
          learning_rate: 3.0e-4, clip_range: 0.2}

  evaluate:
    ks: [0, 1, 2]
    patterns: ["fixed:junction_6"]  # the last view missing for whole episodes (E.2.2), a returns column of its own
    episodes: 5
    seed: 100000
    deterministic: true
    max_episode_steps: null
    reconstruction:
      methods: [f2c, slac, slac_dropout, mvtcae]
      data: held_out               # newly recorded trajectories (Table 3: "unseen trajectories")
      held_out_episodes_per_checkpoint: 2
      held_out_seed: 1000
      max_steps_per_episode: 0

# What this 2-core machine allows in a working session (issue 13): a 300k-step collection run (~30 min at ~170
# PPO steps/s), F2C, SLAC+Dropout and MVTCAE x 3 seeds for 2,000 optimiser steps of 256 windows (~1.6 passes over
# the data; the paper: 50 epochs; one step of the 84-dim LSTM model took ~0.4 s at 512 windows here) (+ the
# drop-rate search 0.2 / 0.6 on seed 0), policies of 100k PPO steps (~10 min each) at k = 0, 1, 2 for F2C,
# SLAC+Dropout and Vanilla-RL, seed 0.
machine:
  run_dir: runs/sumo
  collect: {timesteps: 300000, log_chunk_steps: 50000}
  pretrain:
    methods: [f2c, slac_dropout, mvtcae]
    overrides: ["batch_size=256", "max_steps=2000", "eval_every=500"]
    workers: 2
  policy:
    methods: [f2c, slac_dropout, vanilla]
    seeds: [0]
    timesteps: 100000
    n_envs: 1                      # two units at a time, one SUMO each (in-process): the 2 cores, no IPC
    vec_env: dummy
    workers: 2

# Tiny budgets for tests: seconds per stage, meaningless numbers.
smoke:
  run_dir: runs/sumo_smoke
  collect:
    timesteps: 512
    n_envs: 1
    vec_env: dummy
    checkpoint_every: 256
    record_checkpoints: 2
    episodes_per_checkpoint: 1
    max_episode_steps: 30
    ppo: {n_steps: 128, batch_size: 64}
  pretrain:
    methods: [f2c, slac_dropout, mvtcae, cmc]
    seeds: [0]
    presets: [sumo, smoke]
  policy:
    methods: [f2c, vanilla]
    ks: [1]
    seeds: [0]
    timesteps: 128
    n_envs: 1
    vec_env: dummy
    checkpoint_every: 64
    max_episode_steps: 30
    ppo: {n_steps: 64, batch_size: 32, n_epochs: 1}
  evaluate:
    ks: [0, 1]
    episodes: 1
    max_episode_steps: 30
    reconstruction: {methods: [f2c, slac_dropout, mvtcae], held_out_episodes_per_checkpoint: 1}
