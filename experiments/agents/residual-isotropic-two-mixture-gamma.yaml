# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-isotropic-two-mixture-gamma.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-isotropic-two-mixture-gamma.yaml --seeds 5
kind: residual
env_id: quad_env/Track-v1
scenario: randomized_hard
residual_scale:
- 576.0
- 576.0
- 8.0
observer_taus:
- 0.5
- 1.5
estimate_differences: false
base: linear_error
residual_penalty: 0.1
guard: false
log_std_init: -1.5
eval_freq: 0
checkpoint_freq: 0
ppo:
  gamma: 0.99
  use_sde: false
result:
  what: '`residual-isotropic-two-mixture`, γ 0.99'
  base: law
  seeds: '1'
  nominal: '0.03'
  hard: 80.7 (2/10 failed)
  result: no gain
