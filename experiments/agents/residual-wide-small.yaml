# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-wide-small.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-wide-small.yaml --seeds 5
kind: residual
env:
  scenario: randomized
actor:
  observer_taus:
  - 0.5
  - 1.5
  estimate_differences: false
residual:
  base: linear_error_observer_wide
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: and the x/y half-range 100 m/s⁴
  base: wide
  seeds: '1'
  nominal: –
  hard: '20.1'
  result: superseded by `randomized_sparse`
