# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-randomized-two.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-randomized-two.yaml --seeds 5
kind: direct_randomized
actor:
  observer_taus:
  - 0.5
  - 1.5
  history: 0
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: adds a 0.5 s estimate
  base: –
  seeds: '5'
  nominal: 19.0 ± 21.2
  hard: 67.6 ± 63.4 (2 % failed)
  result: 'seed lottery: `hard` 32–149 cm per seed'
