# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/benchmark-direct-randomized.yaml
# Train and evaluate: quad-env experiments experiments/agents/benchmark-direct-randomized.yaml --seeds 5
kind: direct
env:
  id: quad_env/Track-v1
  scenario: randomized
actor:
  name: odd
  observer_taus:
  - 1.5
ppo:
  ent_coef: 0.005
  n_timesteps: 5005312
  n_envs: 256
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: odd actor + 1.5 s estimate, 5M
  base: –
  seeds: –
  nominal: –
  hard: –
  result: lost to the isotropic actor at 3M
