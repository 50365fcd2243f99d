# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-scheduled.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-scheduled.yaml --seeds 5
kind: residual
env:
  id: quad_env/Track-v1
  scenario: randomized
  guard: false
actor:
  name: scheduled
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
  base: linear_error
  penalty: 0.1
ppo:
  use_sde: false
  n_timesteps: 507904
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
  what: gain-scheduled MLP on estimates + 4-step history, zero start
  base: law
  seeds: '1'
  nominal: '0.03'
  hard: 96.3 (1/10 failed)
  result: 'crashes in wind (12.1 m/s: 162.1, 5/10 failed)'
