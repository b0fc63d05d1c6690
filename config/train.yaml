# MV-SSM pretraining configs (f2c_core.train). `defaults` applies first, then every --preset NAME
# in the order given, then --set key=value overrides (dotted keys reach into `model`).
# Field meanings: f2c_core/train.py TrainConfig and f2c_core/mvssm.py ModelConfig.
defaults:
  method: f2c            # f2c (Eq. 10) | slac (Eq. 7) | mvtcae (Eq. 3) | cmc
  seed: 0
  epochs: 50             # passes over all training windows (paper D.1: 50)
  max_steps: 0           # cap on optimiser steps; 0 = no cap
  batch_size: 512
  seq_len: 8             # H, window length (paper Table 1: 8 for Bipedal)
  lr: 3.0e-4             # Adam (paper Table 1: representation lr 3e-4)
  grad_clip: 100.0
  val_fraction: 0.2      # episodes held out for validation / best-checkpoint selection
  view_dropout: 0.0      # probability a view is hidden from the fusion at a step (the +Dropout variants)
  eval_every: 0          # optimiser steps between validations; 0 = once per epoch
  patience: 0            # stop after this many validations in a row without a new best; 0 = all epochs
  log_every: 10          # optimiser steps between TensorBoard scalars
  threads: 1             # torch intra-op threads
  cmc_temperature: 0.1
  precision: fp32        # fp32 | bf16 (bfloat16 view MLPs/decoders/critic, fp32 belief math) | auto (bf16 on AMX)
  compile: false         # torch.compile the loss: ~30 s once, then faster steps (use for long runs)
  model:
    latent_dim: 24
    hidden_dim: 64
    encoder_layers: 2
    decoder_layers: 2
    transition: mlp      # mlp | gru | none
    transition_layers: 2
    gru_dim: 64
    critic_dim: 64
    decoder_std: 0.3     # Gaussian decoder std on standardised data: weighs Eq. 10's reconstruction by 1/(2 std^2);
                         # 0.3 chosen by the sweep (experiments/bipedal/results/decoder_std_sweep/); models/bipedal_f2c.pt: 1.0
    image_channels: 32

f2c: {method: f2c}
slac: {method: slac}
slac_dropout: {method: slac, view_dropout: 0.4}
slac_dropout_02: {method: slac, view_dropout: 0.2}   # E.1.4 searches the drop rate over 0.2, 0.4, 0.6
slac_dropout_06: {method: slac, view_dropout: 0.6}
mvtcae: {method: mvtcae, model: {transition: none}}
cmc: {method: cmc}
cmc_dropout: {method: cmc, view_dropout: 0.4}
gru: {model: {transition: gru}}
lstm: {model: {transition: lstm}}
# SUMO (paper D.2, Table 2): latent 84 (= the 4 x 21 stacked views), 2 hidden layers of 100 units, H = 10, the
# transition prior 1 LSTM layer + 1 FC layer (experiments/bipedal/pretrain.py applies the method's preset after
# it, so mvtcae keeps transition none)
sumo: {seq_len: 10, model: {latent_dim: 84, hidden_dim: 100, critic_dim: 100, gru_dim: 100, transition: lstm}}
fast: {precision: auto, compile: true}   # long pretraining runs on this machine

# tiny budgets for tests and smoke runs
smoke: {epochs: 2, max_steps: 30, batch_size: 32, eval_every: 15, log_every: 5}
