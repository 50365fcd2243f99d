# PPO hyperparameters of direct agents per env id (rl-baselines3-zoo format, as ppo.yml), sized for
# the batched env: N = 512 envs x 32 steps = 16384 samples per rollout, 8 minibatches x 5 epochs =
# 40 Adam steps per rollout at lr 1e-3 (fewer, smaller steps leave the linear actor's gains short
# of what tracking needs). An entropy bonus keeps the exploration noise from collapsing before the
# agent flies whole episodes. The runs behind these numbers: docs/agents.md.
# The actor is linear (TrainConfig.actor_net); the critic 128 x 128.
quad_env/Track-v1: &direct
  n_timesteps: !!float 3e6
  policy: MlpPolicy
  n_envs: 512
  normalize: true
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 1e-3
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
      pi: []
      vf: [128, 128]
quad_env/Hover-v1: *direct
quad_env/Track-v2: *direct
quad_env/Track-v0: *direct
quad_env/Hover-v0: *direct
