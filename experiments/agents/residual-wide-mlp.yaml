# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-wide-mlp.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-wide-mlp.yaml --seeds 5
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
  what: SB3 MLP, log σ₀ −1.5, lr 1e-3, 576, penalty 0.1)
  base: wide
  seeds: '2'
  nominal: –
  hard: '42.8'
  result: '129 m/s⁴ snap noise: ~40 cm everywhere'
