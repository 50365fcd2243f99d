# PPO hyperparameters per env id, in rl-baselines3-zoo's format (usable with --conf-file).
# agents/train.py reads n_timesteps/n_envs/normalize as defaults of its own options and passes
# the rest to stable_baselines3.PPO. policy_kwargs is a mapping (no string to eval).
quad_env/Track-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_envs: 4
  normalize: true
  n_steps: 1024
  batch_size: 512
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
      pi: [128, 128]
      vf: [128, 128]
quad_env/Hover-v0:
  n_timesteps: !!float 5e5
  policy: MlpPolicy
  n_envs: 4
  normalize: true
  n_steps: 1024
  batch_size: 512
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
      pi: [128, 128]
      vf: [128, 128]

quad_env/Track-v1:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_envs: 4
  normalize: true
  n_steps: 1024
  batch_size: 512
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
      pi: [128, 128]
      vf: [128, 128]
quad_env/Hover-v1:
  n_timesteps: !!float 5e5
  policy: MlpPolicy
  n_envs: 4
  normalize: true
  n_steps: 1024
  batch_size: 512
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
      pi: [128, 128]
      vf: [128, 128]
