# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-odd-hover.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-odd-hover.yaml --seeds 5
kind: direct
env:
  id: quad_env/Hover-v1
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
  what: '`direct-odd` on Hover-v1'
  base: –
  seeds: '5'
  nominal: 1.6 ± 0.7 (Hover)
  hard: –
  result: superseded by `direct-isotropic-hover` (1.1 ± 0.5)
