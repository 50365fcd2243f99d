# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-isotropic-two-sde.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-isotropic-two-sde.yaml --seeds 5
kind: residual
env:
  id: quad_env/Track-v1
  scenario: randomized
  guard: false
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
  base: linear_error
  penalty: 0.1
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: gSDE, 0.5 + 1.5 s estimates, `randomized`
  base: law
  seeds: '5'
  nominal: '0.03'
  hard: 83.2 ± 36.9 (22 % failed)
  result: 'unguarded: `hard` crashes; = `benchmark-residual-isotropic-two-sde`'
