# PPO hyperparameters per env id, in rl-baselines3-zoo's format (usable with --conf-file):
#   python -m rl_zoo3.train --algo ppo --env quad_env/Track-v2 --gym-packages quad_env \
#       --conf-file agents/hyperparams/ppo.yml
# quad-env train passes every key but the zoo's own (n_timesteps, policy, n_envs, normalize: those
# come from the agent kind, agents/registry.py) to stable_baselines3.PPO; the actor's widths are the
# kind's actor_net, net_arch.pi here serves the zoo. policy_kwargs is a mapping (no string to eval).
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

# v1 ids: residual agents on the batched env (vec_env "quad", agents.registry.AGENTS): N = 256
# envs x 32 steps = 8192 samples per rollout, 4 minibatches x 5 epochs at lr 1e-3, as the direct
# agents (ppo_direct.yml) but gamma 0.98 and no entropy bonus; gSDE exploration (use_sde: the
# noise is the actor's input times a matrix drawn per env and held for the rollout, i.e. the
# linear actor's gains are explored, not each step's action; docs/agents.md). The v0
# entries above are sized for DummyVecEnv(4), as rl-zoo3 runs them (tests/test_agents.py).
quad_env/Track-v1: &residual
  n_timesteps: !!float 3e6
  policy: MlpPolicy
  n_envs: 256
  normalize: true
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 1e-3
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: -1
  policy_kwargs:
    net_arch:
      pi: [128, 128]
      vf: [128, 128]
quad_env/Hover-v1: *residual
quad_env/Track-v2: *residual
