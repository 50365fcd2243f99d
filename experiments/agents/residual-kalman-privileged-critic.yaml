# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-kalman-privileged-critic.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-kalman-privileged-critic.yaml --seeds 5
kind: residual
actor:
  privileged_critic: true
result:
  what: '`residual` (on `kalman`) + privileged critic (plant parameters), 2M'
  base: '`kalman`'
  seeds: '1'
  nominal: '0.01'
  hard: '8.41'
  result: 'lost: worse than the plain critic at the same training seed (seed 0) in every disturbed scenario (hard 8.41 against 8.11, sinusoidal 3.10 against 2.42, Neural-Fly 1.24 against 0.92)'
