# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-bootstrapped-finetune.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-bootstrapped-finetune.yaml --seeds 5
kind: direct_bootstrapped
actor:
  history: 0
imitation:
  rounds: 0
  epochs: 30
  critic_warmup: 3
ppo:
  n_timesteps: 300000
result:
  what: behaviour cloning alone (no history, no DAgger), then 300k PPO timesteps at lr 3e-4
  base: '`kalman` cloned'
  seeds: '1'
  nominal: '5.41'
  hard: '19.6'
  result: 'lost: PPO flew the clone off its start (its learning curve on 3 evaluation seeds: nominal 1.01 and `hard` 9.72 cm cloned, 3.91 and 15.7 after 100k, 5.41 and 19.6 at the end; cloned with rounds that restarted the episodes)'
