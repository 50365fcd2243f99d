# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/benchmark-residual.yaml
# Train and evaluate: quad-env experiments experiments/agents/benchmark-residual.yaml --seeds 5
kind: residual
env:
  id: quad_env/Track-v1
  scenario: randomized
  guard: false
actor:
  name: disturbance
  observer_taus:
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
  what: unconstrained linear map on the 1.5 s estimate
  base: law
  seeds: '5'
  nominal: '0.03'
  hard: 62.1 ± 1.3 (5/50 failed)
  result: lost to the isotropic actor
