# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/direct-bootstrapped-finetune-slow.yaml
# Train and evaluate: quad-env experiments experiments/agents/direct-bootstrapped-finetune-slow.yaml --seeds 5
kind: direct_bootstrapped
imitation:
  critic_warmup: 10
ppo:
  n_timesteps: 300000
  learning_rate: 0.0001
result:
  what: the kind's clone (history 3, DAgger), then 300k PPO timesteps at lr 1e-4, the first 10 updates the critic's alone
  base: '`kalman` cloned'
  seeds: '1'
  nominal: '2.01'
  hard: '107.3 (1 of 3 failed)'
  result: 'lost: level for the critic''s 10 updates (nominal 2.10, `hard` 7.33 cm at 100k on 3 evaluation seeds; 1.53 and 6.77 cloned), then one of the 3 `hard` episodes failed from 200k on; 102 s in all; cloned with DAgger rounds that restarted the episodes'
