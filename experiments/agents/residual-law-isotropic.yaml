# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-law-isotropic.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-law-isotropic.yaml --seeds 5
kind: residual
env:
  scenario: randomized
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
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: '`residual-isotropic-two-sde` with both guards'
  base: law
  seeds: '5'
  nominal: '0.03'
  hard: 22.6 ± 1.3 (0/500 failed)
  result: the best residual on the law; lost to riding on a design
