# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-nominal.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-nominal.yaml --seeds 5
kind: direct
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: '`direct-isotropic` on Track-v2'
  base: –
  seeds: '5'
  nominal: 0.57 ± 0.35
  hard: 300 (500/500 failed)
  result: the `direct` kind's setting
