# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-wide.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-wide.yaml --seeds 5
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
  penalty: 0.1
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: law-era settings (576, penalty 0.1, `randomized`) on the wide design
  base: wide
  seeds: '2'
  nominal: –
  hard: '22.5'
  result: 'gains wander: one seed flies 8.5 m/s wind at 8.5 cm'
