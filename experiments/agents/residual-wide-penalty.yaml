# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-wide-penalty.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-wide-penalty.yaml --seeds 5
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
  base: linear_error_observer_wide
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: residual penalty 1
  base: wide
  seeds: '2'
  nominal: –
  hard: '20.7'
  result: superseded by half-range 100 (wind 4.45 → 1.64)
