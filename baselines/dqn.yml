# DQN (stable-baselines3) without action masks: refused actions cost the environment's
# invalid_penalty and change nothing. n_timesteps: environment steps.
default: &default
  n_timesteps: 50000
  n_envs: 1
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [128, 128]
  checkpoint_freq: 25000
  learning_rate: 5.0e-4
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 64
  gamma: 0.99
  train_freq: 4
  target_update_interval: 1000
  exploration_fraction: 0.3
  exploration_final_eps: 0.05

TwoArmsOneMobile-v0:
  <<: *default

TwoArmsTwoMobiles-v0:
  <<: *default

SimpleFactory-v0:
  <<: *default

RandomFactory-v0:
  <<: *default
