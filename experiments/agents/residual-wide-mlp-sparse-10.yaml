# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-wide-mlp-sparse-10.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-wide-mlp-sparse-10.yaml --seeds 5
kind: residual
actor:
  name: all
  observer_taus:
  - 0.5
  - 1.5
  estimate_differences: false
  history: 4
residual:
  base: linear_error_observer_wide
  penalty: 10.0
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
  what: penalty 10
  base: wide
  seeds: '1'
  nominal: '1.19'
  hard: '21.6'
  result: does not remove the nominal cost; `hard` worse
