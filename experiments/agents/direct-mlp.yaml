# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-mlp.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-mlp.yaml --seeds 5
kind: direct
env:
  id: quad_env/Track-v1
actor:
  name: all
ppo:
  batch_size: 8192
  n_epochs: 4
  learning_rate: 0.0003
  ent_coef: 0.005
  n_timesteps: 3006464
  n_envs: 256
  policy_kwargs:
    net_arch:
      pi:
      - 128
      - 128
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: '`direct-linear` with a 128×128 MLP actor'
  base: –
  seeds: –
  nominal: –
  hard: –
  result: not evaluated
