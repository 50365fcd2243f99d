# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-recurrent.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-recurrent.yaml --seeds 5
# The actor: agents.recurrent_policy (zero estimates give exactly zero: tests/test_recurrent.py).
kind: residual
actor:
  name: recurrent
ppo:
  policy_kwargs:
    lstm_hidden_size: 16
result:
  what: bias-free LSTM (16) on the estimate differences, RecurrentPPO, 2M
  base: '`kalman`'
  seeds: '1'
  nominal: '0.01'
  hard: '8.29'
  result: 'lost: level with the base in `hard` (8.29 against 8.01, CIs overlapping), worse than it and than the memoryless residual at the same training seed (seed 0) in the time-varying winds (sinusoidal 3.24 against 2.53 and 2.42, Neural-Fly 1.35 against 0.97 and 0.92); 3,779 timesteps/s against PPO''s 5,815'
