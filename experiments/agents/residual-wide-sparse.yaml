# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-wide-sparse.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-wide-sparse.yaml --seeds 5
kind: residual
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
  what: and `randomized_sparse` (2M row)
  base: wide
  seeds: '2'
  nominal: '0.01'
  hard: '20.0'
  result: the `residual` kind's setting, on the wide design
