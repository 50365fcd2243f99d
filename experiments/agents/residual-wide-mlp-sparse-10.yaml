# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-wide-mlp-sparse-10.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-wide-mlp-sparse-10.yaml --seeds 5
kind: residual
actor: all
observer_taus:
- 0.5
- 1.5
estimate_differences: false
actor_net:
- 64
- 64
history: 4
base: linear_error_observer_wide
residual_penalty: 10.0
eval_freq: 0
checkpoint_freq: 0
ppo:
  learning_rate: 0.0003
result:
  what: penalty 10
  base: wide
  seeds: '1'
  nominal: '1.19'
  hard: '21.6'
  result: does not remove the nominal cost; `hard` worse
