# A recorded training configuration, resolved (every setting named; docs/agents.md has its row).
# Train: quad-env train --config experiments/agents/direct-randomized-memoryless.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-randomized-memoryless.yaml --seeds 5
env_id: quad_env/Track-v2
kind: direct_randomized
actor: odd_isotropic
scenario: randomized
reference: figure8
total_timesteps: 3014656
seed: 0
n_envs: 512
vec_env: quad
env_threads: 2
residual_scale:
- 576.0
- 576.0
- 8.0
integral: false
observer_taus:
- 1.5
estimate_differences: false
actor_net: []
history: 0
actor_init: zero
base: linear_error
residual_penalty: 0.1
tilt_penalty: 0.0
tilt_margin: 0.8
guard: false
privileged_critic: false
env_kwargs: {}
ppo:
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
    net_arch:
      vf:
      - 128
      - 128
log_std_init: -1.5
eval_freq: 0
eval_episodes: 3
eval_scenarios:
- nominal
- hard
checkpoint_freq: 0
runs_dir: runs
progress_bar: true
