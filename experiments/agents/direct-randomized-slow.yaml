# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-randomized-slow.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-randomized-slow.yaml --seeds 5
kind: direct_randomized
actor:
  history: 0
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: isotropic direct actor, `randomized`, the 1.5 s estimate
  base: –
  seeds: '5'
  nominal: 15.6 ± 6.3
  hard: 46.4 ± 7.2 (0/500 failed)
  result: lost to a 4-step history (the kind)
