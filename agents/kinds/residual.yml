# The default residual agent: PPO on the Kalman design (`kalman`), an isotropic linear actor on the
# differences of three disturbance estimates, gSDE exploration. Why each setting: docs/agents.md.
# The env-id mappings at the end are its PPO part in rl-baselines3-zoo's format (agents.config).
summary: "residual PPO on the Kalman design: isotropic linear actor on the differences of three estimates, gSDE"
env:
  id: quad_env/Track-v2
  scenario: randomized_sparse
  reference: figure8
  kwargs: {}
  guard: true
  tilt: null
  vec_env: quad
  threads: 2
actor:
  name: isotropic
  observer_taus: [0.04, 0.12, 0.4]
  estimate_differences: true
  integral: true
  history: 0
  privileged_critic: false
residual:
  base: kalman
  scale: [100.0, 100.0, 8.0]
  penalty: 1.0
  init: zero
# N = 256 envs x 32 steps = 8192 samples per rollout, 4 minibatches x 5 epochs at lr 1e-3; gSDE
# (the noise is the actor's input times a matrix drawn per env and held for the rollout, so the
# linear actor's gains are explored, not each step's action).
quad_env/Track-v2: &ppo
  n_timesteps: 2000000
  n_envs: 256
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.001
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: -1
  policy_kwargs:
    log_std_init: -2.0
    net_arch: {pi: [], vf: [128, 128]}
quad_env/Track-v1: *ppo
quad_env/Hover-v1: *ppo
