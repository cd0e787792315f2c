# MaskablePPO (sb3-contrib): PPO that never samples an action the mask forbids.
# rl-baselines3-zoo style: one entry per environment (mhandling/ left out), `default` for the
# others. n_timesteps: environment steps. Budgets sized for a shared 2-core machine
# (about 1,400 steps/s on one core).
default: &default
  n_timesteps: 100000
  n_envs: 4
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [128, 128]
  checkpoint_freq: 25000
  learning_rate: 3.0e-4
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.01

TwoArmsOneMobile-v0:
  <<: *default

TwoArmsTwoMobiles-v0:
  <<: *default

SimpleFactory-v0:
  <<: *default

RandomFactory-v0:
  <<: *default
  n_timesteps: 200000
