algo: bc
env: TwoArmsTwoMobiles-v0
n_timesteps: 2000
n_envs: 1
policy: MlpPolicy
policy_kwargs:
  net_arch:
  - 128
  - 128
env_kwargs: {}
checkpoint_freq: 1000
hyperparameters:
  demo_episodes: 5
  demos: null
  batch_size: 128
  learning_rate: 0.001
  finetune_timesteps: 0
  finetune:
    n_steps: 256
    batch_size: 256
    learning_rate: 0.0001
source: /work/wt/issue6/baselines/bc.yml
env_id: TwoArmsTwoMobiles-v0
seed: 0
