# PPO (stable-baselines3) without action masks: refused actions cost the environment's
# invalid_penalty and change nothing. n_timesteps: environment steps.
default: &default
  n_timesteps: 50000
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
