# Behaviour cloning of the expert into a MaskablePPO policy (mhandling.baselines.bc):
# cross-entropy of the expert's action under the masked action distribution.
# n_timesteps: supervised minibatch updates. demo_episodes: expert episodes recorded with
# seeds seed, seed + 1, ... (every episode is the same factory on the bundled ones).
# finetune_timesteps: MaskablePPO steps after cloning (0: none), with the `finetune` settings.
default: &default
  n_timesteps: 2000
  n_envs: 1
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [128, 128]
  checkpoint_freq: 1000
  demo_episodes: 5
  batch_size: 128
  learning_rate: 1.0e-3
  finetune_timesteps: 0
  finetune:
    n_steps: 256
    batch_size: 256
    learning_rate: 1.0e-4

TwoArmsOneMobile-v0:
  <<: *default

TwoArmsTwoMobiles-v0:
  <<: *default

SimpleFactory-v0:
  <<: *default

RandomFactory-v0:
  <<: *default
  n_timesteps: 5000
  demo_episodes: 300
