# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-isotropic.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-isotropic.yaml --seeds 5
kind: direct
env:
  id: quad_env/Track-v1
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: odd isotropic actor, N 512, bonus 0.01 (Track-v1)
  base: –
  seeds: '5'
  nominal: 1.79 ± 1.76
  hard: –
  result: '`direct-nominal` on Track-v1'
