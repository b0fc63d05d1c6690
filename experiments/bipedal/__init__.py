"""BipedalWalker-v3 pipeline (paper section 5.1, appendix D.1): collect -> pretrain -> PPO on the representation."""
