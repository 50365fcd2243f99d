# The default direct agent: PPO commanding v itself, an odd isotropic linear actor on the
# observation, trained on the nominal model. Why each setting: docs/agents.md.
# The env-id mappings at the end are its PPO part in rl-baselines3-zoo's format (agents.config).
summary: "direct PPO: isotropic linear actor, trained on the nominal model"
env:
  id: quad_env/Track-v2
  scenario: nominal
  reference: figure8
  kwargs: {}
  guard: false
  tilt: null
  vec_env: quad
  threads: 2
actor:
  name: odd_isotropic
  observer_taus: []
  estimate_differences: false
  integral: false
  history: 0
  privileged_critic: false
# N = 512 envs x 32 steps = 16384 samples per rollout, 8 minibatches x 5 epochs = 40 Adam steps per
# rollout at lr 1e-3 (fewer, smaller steps leave the linear actor's gains short of what tracking
# needs); an entropy bonus keeps the exploration noise from collapsing before the agent flies
# whole episodes.
quad_env/Track-v2: &ppo
  n_timesteps: 3000000
  n_envs: 512
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.001
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs:
    log_std_init: -1.5
    net_arch: {pi: [], vf: [128, 128]}
quad_env/Track-v1: *ppo
quad_env/Hover-v1: *ppo
