# The student of the privileged teacher (`teacher`): a residual on the Kalman design (`kalman`)
# whose bias-free tanh MLP (64 x 64) reads only what a real controller reads -- the estimate
# differences -- and its own 4-step history of measurements, distilled by DAgger from the teacher
# on the training distribution (agents.imitation; the teacher trains first, with the same seed, and
# its budget is part of this kind's). Why each setting: docs/learning.md.
# The env-id mappings at the end are its PPO part in rl-baselines3-zoo's format (agents.config).
summary: "student: residual on the Kalman design distilled by DAgger from the privileged teacher, a bias-free tanh MLP of its estimate differences and a 4-step measurement history"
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
  history: 4
  privileged_critic: false
residual:
  base: kalman
  scale: [100.0, 100.0, 8.0]
  penalty: 1.0
  init: zero
# 256 envs x 200 steps flown by the teacher, then 3 DAgger rounds of as many steps flown by the
# student, the episodes continued from round to round; 20 passes of the regression per round;
# PPO's one rollout trains the critic alone.
imitation:
  expert: teacher
  steps: 200
  rounds: 3
  epochs: 20
  learning_rate: 0.001
  critic_warmup: 1
# N = 256 envs x 32 steps = 8192 samples per rollout (one: the critic's); gSDE for a fine-tuning.
quad_env/Track-v2: &ppo
  n_timesteps: 8192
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
    net_arch: {pi: [64, 64], vf: [128, 128]}
quad_env/Track-v1: *ppo
quad_env/Hover-v1: *ppo
