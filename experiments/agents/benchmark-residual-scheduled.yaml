# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/benchmark-residual-scheduled.yaml
# Train and evaluate: quad-env experiments experiments/agents/benchmark-residual-scheduled.yaml --seeds 5
kind: residual
env_id: quad_env/Track-v1
actor: scheduled
scenario: randomized
residual_scale:
- 576.0
- 576.0
- 8.0
observer_taus:
- 0.5
- 1.5
estimate_differences: false
actor_net:
- 64
- 64
history: 4
base: linear_error
residual_penalty: 0.1
guard: false
log_std_init: -1.5
eval_freq: 0
checkpoint_freq: 0
ppo:
  use_sde: false
result:
  what: gain-scheduled MLP 64×64, 4-step history
  base: law
  seeds: '5'
  nominal: '0.03'
  hard: 119.1 ± 49.0 (24 % failed)
  result: scheduled gains crash in wind
