# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/kalman-residual-differences-slow.yaml
# Train and evaluate: quad-env experiments experiments/agents/kalman-residual-differences-slow.yaml --seeds 5
kind: residual
actor:
  observer_taus:
  - 0.1
  - 0.3
  - 1.5
ppo:
  n_timesteps: 507904
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: differences against a 1.5 s estimate, 500k
  base: bank
  seeds: '1'
  nominal: '0.01'
  hard: '11.8'
  result: steady wind 0.27
