# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/benchmark-direct.yaml
# Train and evaluate: quad-env experiments experiments/agents/benchmark-direct.yaml --seeds 5
kind: direct
env:
  id: quad_env/Track-v1
actor:
  name: odd
ppo:
  ent_coef: 0.005
  n_timesteps: 3006464
  n_envs: 256
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: odd (bias-free) linear actor, N 256, bonus 0.005
  base: –
  seeds: '5'
  nominal: 6.05 ± 2.39
  hard: –
  result: lost to the isotropic actor (1.79)
