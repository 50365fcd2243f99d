# The bootstrapped direct agent: the Kalman design (`kalman`) cloned into an odd isotropic linear
# actor on the observation, three disturbance estimates, the error integral and a 3-step history,
# behaviour cloning then DAgger on the training distribution (agents.imitation), with the tilt
# guard on its v (env.guard). Why each setting: docs/learning.md.
# The env-id mappings at the end are its PPO part in rl-baselines3-zoo's format (agents.config).
summary: "direct PPO bootstrapped by cloning the Kalman design: isotropic linear actor on the observation, three estimates and the integral"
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
  name: odd_isotropic
  observer_taus: [0.04, 0.12, 0.4]
  estimate_differences: false
  integral: true
  history: 3
  privileged_critic: false
# 256 envs x 200 steps of the design's flights, then 3 DAgger rounds of as many steps flown by the
# clone, the episodes continued from round to round (16 s in all: whole episodes, autoresets
# included); 20 passes of the regression per round. PPO's one rollout trains
# the critic alone: every fine-tuning of the actor tried so far flew worse than the clone
# (experiments/agents/direct-bootstrapped-finetune*.yaml).
imitation:
  expert: kalman
  steps: 200
  rounds: 3
  epochs: 20
  learning_rate: 0.003
  critic_warmup: 1
# N = 256 envs x 32 steps = 8192 samples per rollout; a small exploration noise (the cloned actor
# already flies) and a small step size for a fine-tuning (a longer n_timesteps).
quad_env/Track-v2: &ppo
  n_timesteps: 8192
  n_envs: 256
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    log_std_init: -4.0
    net_arch: {pi: [], vf: [128, 128]}
quad_env/Track-v1: *ppo
quad_env/Hover-v1: *ppo
