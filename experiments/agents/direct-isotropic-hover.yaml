# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-isotropic-hover.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-isotropic-hover.yaml --seeds 5
kind: direct
env:
  id: quad_env/Hover-v1
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: '`direct-isotropic` on Hover-v1'
  base: –
  seeds: '5'
  nominal: 1.1 ± 0.5 (Hover)
  hard: –
  result: default direct settings on Hover-v1; 0/50 failed
