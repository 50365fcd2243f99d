# A recorded training configuration, resolved (every setting named; docs/agents.md has its row).
# Train: quad-env train --config experiments/agents/benchmark-residual-mlp-observer-tuned.yaml
# Train and evaluate: quad-env experiments experiments/agents/benchmark-residual-mlp-observer-tuned.yaml --seeds 5
env_id: quad_env/Track-v2
kind: residual
actor: all
scenario: randomized_sparse
reference: figure8
total_timesteps: 2007040
seed: 0
n_envs: 256
vec_env: quad
env_threads: 2
residual_scale:
- 100.0
- 100.0
- 8.0
integral: true
observer_taus:
- 0.3187057191397035
- 0.12293779423689993
- 1.5
estimate_differences: false
actor_net:
- 64
- 64
history: 4
actor_init: zero
base: linear_error_observer_tuned
residual_penalty: 3.0
tilt_penalty: 0.0
tilt_margin: 0.8
guard: true
privileged_critic: false
env_kwargs: {}
ppo:
  use_sde: true
  learning_rate: 0.0003
  n_steps: 32
  batch_size: 2048
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  sde_sample_freq: -1
  policy_kwargs:
    net_arch:
      vf:
      - 128
      - 128
log_std_init: -2.0
eval_freq: 0
eval_episodes: 3
eval_scenarios:
- nominal
- hard
checkpoint_freq: 0
runs_dir: runs
progress_bar: true
