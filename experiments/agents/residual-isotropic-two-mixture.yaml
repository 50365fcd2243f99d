# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-isotropic-two-mixture.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-isotropic-two-mixture.yaml --seeds 5
kind: residual
env:
  id: quad_env/Track-v1
  scenario: randomized_hard
  guard: false
actor:
  observer_taus:
  - 0.5
  - 1.5
  estimate_differences: false
residual:
  scale:
  - 576.0
  - 576.0
  - 8.0
  base: linear_error
  penalty: 0.1
ppo:
  use_sde: false
  policy_kwargs:
    log_std_init: -1.5
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: '`residual-isotropic-two` on `randomized_hard`'
  base: law
  seeds: '1'
  nominal: '0.03'
  hard: 79.2 (2/10 failed)
  result: 17/100 `hard` crashes; the mixture did not help
