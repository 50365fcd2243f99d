# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/benchmark-direct-randomized.yaml
# Train and evaluate: quad-env experiments experiments/agents/benchmark-direct-randomized.yaml --seeds 5
kind: direct
env_id: quad_env/Track-v1
actor: odd
scenario: randomized
total_timesteps: 5005312
n_envs: 256
observer_taus:
- 1.5
eval_freq: 0
checkpoint_freq: 0
ppo:
  ent_coef: 0.005
result:
  what: odd actor + 1.5 s estimate, 5M
  base: –
  seeds: –
  nominal: –
  hard: –
  result: lost to the isotropic actor at 3M
