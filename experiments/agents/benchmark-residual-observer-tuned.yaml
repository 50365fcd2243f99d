# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/benchmark-residual-observer-tuned.yaml
# Train and evaluate: quad-env experiments experiments/agents/benchmark-residual-observer-tuned.yaml --seeds 5
kind: residual
actor:
  observer_taus:
  - 0.3187057191397035
  - 0.12293779423689993
  - 1.5
  estimate_differences: false
residual:
  base: linear_error_observer_tuned
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: isotropic on the design's estimates + a 1.5 s one
  base: obs
  seeds: '5'
  nominal: '0.00'
  hard: 12.6 ± 0.2 (0/500 failed)
  result: the previous `residual` kind; lost to the bank as base
