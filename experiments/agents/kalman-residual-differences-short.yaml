# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/kalman-residual-differences-short.yaml
# Train and evaluate: quad-env experiments experiments/agents/kalman-residual-differences-short.yaml --seeds 5
kind: residual
ppo:
  n_timesteps: 507904
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: the `residual` kind at 500k
  base: bank
  seeds: '1'
  nominal: '0.01'
  hard: '12.3'
  result: steady wind 0.02 (= the bank)
