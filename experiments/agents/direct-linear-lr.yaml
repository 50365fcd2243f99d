# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-linear-lr.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-linear-lr.yaml --seeds 5
kind: direct
env:
  id: quad_env/Track-v1
actor:
  name: all
ppo:
  ent_coef: 0.005
  n_timesteps: 3006464
  n_envs: 256
run:
  eval_freq: 0
  checkpoint_freq: 0
result:
  what: 4 minibatches × 5 epochs, lr 1e-3
  base: –
  seeds: '1'
  nominal: '10.5'
  hard: –
  result: flew, but bias + centring gave constant offsets → odd actor
