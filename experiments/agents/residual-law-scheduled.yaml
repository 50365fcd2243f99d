# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-law-scheduled.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-law-scheduled.yaml --seeds 5
kind: residual
env:
  scenario: randomized
actor:
  name: scheduled
  observer_taus:
  - 0.5
  - 1.5
  estimate_differences: false
  history: 4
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
    net_arch:
      pi:
      - 64
      - 64
    log_std_init: -1.5
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: gain-scheduled MLP with both guards (retired `residual_mlp`)
  base: law
  seeds: '5'
  nominal: –
  hard: 86.0 ± 32.0 (12.8 % of 500 failed)
  result: scheduled gains fail in wind
