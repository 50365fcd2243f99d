# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-odd.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-odd.yaml --seeds 5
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
  what: bias-free linear actor on the RMS-scaled observation
  base: –
  seeds: '5'
  nominal: 6.05 ± 2.39
  hard: –
  result: lost to the isotropic actor; same settings as `benchmark-direct`
