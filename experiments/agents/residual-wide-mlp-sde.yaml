# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-wide-mlp-sde.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-wide-mlp-sde.yaml --seeds 5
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
  policy_kwargs:
    net_arch:
      pi:
      - 64
      - 64
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: gSDE, log σ₀ −2, penalty 1, lr 3e-4
  base: wide
  seeds: '1'
  nominal: –
  hard: '18.3'
  result: '576 range: wind 8.5 at 13.5'
