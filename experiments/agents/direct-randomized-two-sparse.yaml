# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-randomized-two-sparse.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-randomized-two-sparse.yaml --seeds 5
kind: direct_randomized
env:
  scenario: randomized_sparse
actor:
  observer_taus:
  - 0.5
  - 1.5
  history: 0
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: and `randomized_sparse`
  base: –
  seeds: '1'
  nominal: '7.34'
  hard: '97.6'
  result: 'half the episodes windless: too little wind to learn'
