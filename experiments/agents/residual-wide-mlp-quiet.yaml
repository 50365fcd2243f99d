# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-wide-mlp-quiet.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-wide-mlp-quiet.yaml --seeds 5
kind: residual
env:
  scenario: randomized
actor:
  name: all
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
  base: linear_error_observer_wide
ppo:
  learning_rate: 0.0003
  use_sde: false
  policy_kwargs:
    net_arch:
      pi:
      - 64
      - 64
    log_std_init: -3.0
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: log σ₀ −3, penalty 1, lr 3e-4
  base: wide
  seeds: '1'
  nominal: –
  hard: '25.7'
  result: superseded by gSDE (18.3)
