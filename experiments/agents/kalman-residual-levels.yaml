# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/kalman-residual-levels.yaml
# Train and evaluate: quad-env experiments experiments/agents/kalman-residual-levels.yaml --seeds 5
kind: residual
actor:
  observer_taus:
  - 0.1
  - 0.3
  - 1.5
  estimate_differences: false
ppo:
  n_timesteps: 507904
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: estimate levels (0.1, 0.3, 1.5 s), 500k
  base: bank
  seeds: '1'
  nominal: '0.01'
  hard: '12.0'
  result: 'steady wind 1.17 (the bank: 0.02)'
