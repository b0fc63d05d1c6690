# The BipedalWalker-v3 evaluation protocol of Fuse2Control (paper section 5.1, appendix D.1, E.1.4, E.2.3):
#   stage 1  experiments.bipedal.collect   PPO expert on the full state + complete-view trajectories
#   stage 2  experiments.bipedal.pretrain  every representation method x seed on RUN/data/trajectories.npz
#   stage 3  experiments.bipedal.policy    PPO on each frozen representation (+ Vanilla-RL) with missing views
#   stage 4  experiments.bipedal.evaluate  returns at k = 0..4 missing views (Fig. 3) + reconstruction (Table 3)
# Run all of it with `python -m experiments.bipedal.protocol --protocol full|reduced|smoke`.
#
# `defaults` applies first; the named protocol block (full, reduced, smoke) is merged over it key by key
# (nested mappings merge, lists and scalars replace); then `--set section.key=value` overrides (YAML values).
# The stage commands (policy.py, evaluate.py) read the same file with `--protocol NAME` (default: defaults only).
defaults:
  run_dir: runs/bipedal_protocol   # every stage writes under here (RUN/ppo, RUN/data, RUN/pretrain, ...)
  views: config/bipedal.yaml       # scenario YAML: the paper's 5 views (angles, angular speeds, hull velocity,
                                   # contacts, lidar)

  collect:                         # stage 1: flags of experiments.bipedal.collect (see its --help)
    timesteps: 3000000             # PPO expert timesteps (paper D.1 step 1: 3M)
    n_envs: 4                      # envs in the expert's DummyVecEnv
    seed: 0                        # expert PPO + recorded episodes
    checkpoint_every: 100000       # expert checkpoint interval (the data is recorded from several of them)
    record_checkpoints: 6          # checkpoints recorded from (weak ones included: the data covers falls)
    episodes_per_checkpoint: 10    # complete-view episodes recorded per checkpoint
    record_noise: 0.1              # std of Gaussian noise on each recorded action (noisy rollouts of the expert)
    log_training: true             # log every transition of the expert's PPO run into the data (paper D.1: the
                                   # whole run, falls and early gaits included; RUN/data/training_log/)
    max_episode_steps: null        # null = the registered 1600
    ppo: {}                        # overrides of collect.ZOO_PPO, e.g. {n_steps: 256}

  pretrain:                        # stage 2 (paper D.1 step 2)
    methods: [f2c, slac, slac_dropout, mvtcae, cmc]   # presets of config/train.yaml (cmc_dropout also exists, E.1.4)
    seeds: [0, 1, 2, 3, 4]         # paper: seeds 0..4
    presets: []                    # extra presets applied after the method's (e.g. [fast] = bf16 + torch.compile)
    overrides: []                  # f2c_core.train key=value overrides, e.g. ["epochs=10"]
    workers: 1                     # units trained in parallel processes
    threads: 1                     # torch threads per unit

  policy:                          # stage 3 (paper D.1 step 3): PPO on the frozen representation
    methods: [f2c, slac, slac_dropout, mvtcae, cmc, vanilla]   # vanilla = PPO on raw views + mean imputation
    ks: [0, 1, 2, 3, 4]            # missing views per step while training; one policy per k (paper), or
                                   # `random` = k drawn uniformly in 0..V-1 at EVERY step (one policy for all k)
    seeds: [0, 1, 2, 3, 4]         # policy seed s uses the representation pretrained with seed s (paper D.1)
    workers: 1                     # policy units trained in parallel processes (protocol.py only)
    timesteps: 3000000             # PPO timesteps per policy (paper: 3M)
    n_envs: 4                      # simulator copies in one process (one rollout = n_envs * ppo.n_steps samples)
    vec_env: batched               # batched = MultiViewVecEnv (views, masks, belief computed once for all envs);
                                   # dummy = SB3 DummyVecEnv over per-env wrapper stacks (same observations, slower)
    fused_adam: true               # torch's fused Adam for the PPO optimiser (same update, faster; algo sb3)
    algo: numpy                    # PPO code: numpy = f2c_core.numpy_ppo.NumpyPPO (SB3's PPO, numpy arithmetic,
                                   # ~7x cheaper updates, same parameters to ~1e-7); sb3 = stable_baselines3.PPO;
                                   # sbx = sbx-rl's JAX PPO (pip install sbx-rl). Checkpoints are SB3's either way
    checkpoint_every: 100000       # checkpoint RUN/policy/<unit>/ppo_<steps>_steps.zip (+ VecNormalize) interval;
                                   # a rerun resumes from the latest for the remaining timesteps
    max_episode_steps: null        # env step limit (null = 1600); small for smoke runs
    use_variance: false            # belief observation = [mean, logvar] instead of the mean (F2C/SLAC/MVTCAE)
    val_fraction: 0.2              # train/validation episode split; Vanilla-RL's fill = means of the TRAIN split
                                   # (paper D.1), same split as f2c_core.train with the policy's seed
    threads: 1                     # torch threads per policy process
    init_from: ""                  # warm start new units from this SB3 PPO zip (+ _vecnormalize.pkl beside it)
                                   # trained on the same representation; "" = from scratch
    normalize_obs: true            # VecNormalize on the policy input (the latent or the raw views)
    normalize_reward: true         # VecNormalize reward scaling (gamma = PPO gamma), as the RL Zoo does
    policy_kwargs: {}              # SB3 MlpPolicy kwargs (default 64-64 tanh; e.g. {net_arch: [64, 64]})
    ppo:                           # SB3 PPO kwargs; defaults = RL Zoo BipedalWalker-v3 (collect.ZOO_PPO). Minibatch
                                   # 256 over 16 envs x 512 steps is ~2x faster but learns slower (bench/README.md)
      n_steps: 2048                #   rollout length per env
      batch_size: 64               #   minibatch size
      gae_lambda: 0.95
      gamma: 0.999
      n_epochs: 10                 #   passes over a rollout per update
      ent_coef: 0.0
      learning_rate: 3.0e-4
      clip_range: 0.18
    # The paper's own PPO (Table 1, Barhate 2021) differs: rollout 4000, batch 4000, 80 epochs, gamma 0.99,
    # clip 0.2, entropy 0.005, actor lr 3e-4 / critic lr 1e-3 (SB3 has one lr). To approximate it set e.g.
    # ppo: {n_steps: 1000, batch_size: 4000, n_epochs: 80, gamma: 0.99, clip_range: 0.2, ent_coef: 0.005}
    # with n_envs: 4.

  evaluate:                        # stage 4
    ks: [0, 1, 2, 3, 4]            # evaluation patterns random_k:k (k views dropped at random every step)
    patterns: []                   # named missing-view patterns evaluated beside, e.g. ["fixed:lidar"] (one view
                                   # missing for whole episodes): a returns column each
    episodes: 10                   # seeded episodes per (policy, k); the same seeds for every policy
    seed: 100000                   # base of the evaluation episode seeds (disjoint from training seeds)
    deterministic: true            # mean action of the policy
    max_episode_steps: null        # null = 1600
    reconstruction:                # Table 3 style (E.2.3): every subset of views missing for whole episodes
      methods: [f2c, slac, slac_dropout, mvtcae]      # MV-SSMs only (CMC has no decoders)
      data: held_out               # held_out = RUN/data/held_out.npz recorded below (falls back to val if no
                                   # expert checkpoints), val = each seed's validation split, or a .npz path
      held_out_episodes_per_checkpoint: 4   # new episodes from the expert checkpoints (paper: "a new dataset")
      held_out_seed: 1000          # recording seed of the held-out episodes (stage 1 used collect.seed)
      max_steps_per_episode: 0     # 0 = whole episodes

# Paper protocol (D.1): 5 methods + Vanilla-RL, one policy per k = 0..4, 5 seeds, 3M PPO steps each.
# 150 policies: days on this 2-core machine (the paper used 40 32-core machines); parallel workers help.
full:
  run_dir: runs/bipedal_full
  pretrain: {workers: 2}
  policy: {workers: 2}

# The paper's protocol sized for this 2-core machine (issue 10 step 4): one PPO per fixed k (k views drawn
# uniformly at random at every step), k = 0..4 for F2C and Vanilla-RL, k = 2 and 4 for the other representations,
# 3 seeds, 1.5M PPO steps per policy (the paper: 3M), 54 policies (about 8 h at ~2 x 2,900 steps/s); pretraining on
# the 3M-step data (stage 1 = `python -m experiments.bipedal.collect --run-dir runs/bipedal_v2 --timesteps 3000000
# --n-envs 4 --record-noise 0.1`, reused with --stage1-from runs/bipedal_v2) with the sweep's decoder_std 0.3
# (experiments/bipedal/results/decoder_std_sweep/) until validation stops improving (patience 4 validations of
# 1,000 steps, at most 30,000 steps). Every stage resumes where it stopped: rerun the same command.
paper:
  run_dir: runs/bipedal_paper
  pretrain:
    seeds: [0, 1, 2]
    presets: [fast]
    overrides: ["model.decoder_std=0.3", "max_steps=30000", "eval_every=1000", "patience=4"]
    workers: 2
  policy:
    ks: {f2c: [0, 1, 2, 3, 4], vanilla: [0, 1, 2, 3, 4], default: [2, 4]}
    seeds: [0, 1, 2]
    timesteps: 1500000
    workers: 2
  evaluate:
    reconstruction: {held_out_episodes_per_checkpoint: 2, max_steps_per_episode: 500}

# Fits this 2-core machine: one policy per method trained with a random k per STEP, evaluated at every k,
# 3 seeds, 500k PPO steps per policy, 10-epoch pretraining. Stage 1 settings equal the standalone
# `python -m experiments.bipedal.collect --run-dir runs/bipedal --timesteps 3000000 --n-envs 4`, so
# `--stage1-from runs/bipedal` reuses that expert and its trajectories (linked into run_dir).
reduced:
  run_dir: runs/bipedal_reduced
  pretrain:
    seeds: [0, 1, 2]
    presets: [fast]                # bf16 + torch.compile: ~2x faster steps, same validation loss (bench/README.md)
    overrides: ["epochs=10"]
    workers: 2                     # one unit per core
  policy:
    ks: [random]
    seeds: [0, 1, 2]
    timesteps: 500000
    checkpoint_every: 50000
    workers: 2
  evaluate:
    episodes: 5
    reconstruction: {held_out_episodes_per_checkpoint: 2, max_steps_per_episode: 500}

# Tiny budgets for CI and tests: seconds per unit, meaningless numbers.
smoke:
  run_dir: runs/bipedal_smoke
  collect:
    timesteps: 1024
    n_envs: 1
    checkpoint_every: 512
    record_checkpoints: 2
    episodes_per_checkpoint: 2
    max_episode_steps: 40
    ppo: {n_steps: 256}
  pretrain:
    methods: [f2c, slac, mvtcae, cmc]
    seeds: [0]
    presets: [smoke]
  policy:
    methods: [f2c, cmc, vanilla]
    ks: [random]
    seeds: [0]
    timesteps: 256
    n_envs: 2
    checkpoint_every: 128
    max_episode_steps: 40
    ppo: {n_steps: 64, batch_size: 32, n_epochs: 1}
  evaluate:
    episodes: 1
    max_episode_steps: 40
    reconstruction: {methods: [f2c, slac, mvtcae], held_out_episodes_per_checkpoint: 1}
