# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-isotropic-two.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-isotropic-two.yaml --seeds 5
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
ppo:
  use_sde: false
  policy_kwargs:
    log_std_init: -1.5
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: isotropic on 0.5 + 1.5 s estimates, zero start
  base: law
  seeds: '3'
  nominal: '0.03'
  hard: 81.3 / 82.0 / 83.1 (2/10 each)
  result: learned z gains lose `hard` seeds (11/100)
