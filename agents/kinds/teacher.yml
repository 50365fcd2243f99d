# The privileged teacher: residual PPO on the Kalman design (`kalman`) whose bias-free linear actor
# reads the estimate differences and then what no real controller has: the plant's parameters
# (minus the nominal plant's) and the error of the base's estimate (the true disturbance of the
# last step minus the base's d_hat). It flies only
# where its env gives it the truth (training; an evaluation that binds it); the `student` kind
# distils it. Why each setting: docs/learning.md.
# The env-id mappings at the end are its PPO part in rl-baselines3-zoo's format (agents.config).
summary: "privileged teacher: residual PPO on the Kalman design, a bias-free linear map of its estimate differences, the plant's parameters and the error of its estimate"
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
  name: disturbance
  observer_taus: [0.04, 0.12, 0.4]
  estimate_differences: true
  integral: true
  history: 0
  privileged_critic: false
  privileged_actor: true
residual:
  base: kalman
  scale: [100.0, 100.0, 8.0]
  penalty: 1.0
  init: zero
# N = 256 envs x 32 steps = 8192 samples per rollout, 4 minibatches x 5 epochs at lr 1e-3; gSDE.
quad_env/Track-v2: &ppo
  n_timesteps: 1000000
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
