# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/benchmark-residual-mlp-observer-tuned.yaml
# Train and evaluate: quad-env experiments experiments/agents/benchmark-residual-mlp-observer-tuned.yaml --seeds 5
kind: residual
actor:
  name: all
  observer_taus:
  - 0.3187057191397035
  - 0.12293779423689993
  - 1.5
  estimate_differences: false
  history: 4
residual:
  base: linear_error_observer_tuned
  penalty: 3.0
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
  what: SB3 MLP 64×64 on everything + 4-step history, penalty 3
  base: obs
  seeds: '5'
  nominal: 0.71 ± 0.20
  hard: 12.4 ± 0.5 (0/500 failed)
  result: 'the retired `residual_mlp` kind: 7–9 cm on held-out references'
