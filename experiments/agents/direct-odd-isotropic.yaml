# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-odd-isotropic.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-odd-isotropic.yaml --seeds 5
kind: direct
env:
  id: quad_env/Track-v1
ppo:
  ent_coef: 0.005
  n_timesteps: 3006464
  n_envs: 256
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: '`direct-odd` with the isotropic actor (14 weights, not 69), N 256'
  base: –
  seeds: '5'
  nominal: 4.34 ± 1.06
  hard: –
  result: 'superseded: N 512 + bonus 0.01 (`direct-isotropic`, 1.79)'
