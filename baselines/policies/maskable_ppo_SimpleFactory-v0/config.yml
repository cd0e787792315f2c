algo: maskable_ppo
env: SimpleFactory-v0
n_timesteps: 100000
n_envs: 4
policy: MlpPolicy
policy_kwargs:
  net_arch:
  - 128
  - 128
env_kwargs: {}
checkpoint_freq: 25000
hyperparameters:
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.01
source: /work/wt/issue6/baselines/maskable_ppo.yml
env_id: SimpleFactory-v0
seed: 0
