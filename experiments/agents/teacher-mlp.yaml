# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/teacher-mlp.yaml
# Train and evaluate: quad-env experiments experiments/agents/teacher-mlp.yaml --seeds 5
kind: teacher
ppo:
  policy_kwargs:
    net_arch: {pi: [64, 64]}
result:
  what: the privileged teacher with a bias-free tanh MLP (64 x 64) instead of the linear map, 1M
  base: '`kalman`'
  seeds: '1'
  nominal: '0.01'
  hard: '7.88 ± 1.18'
  result: 'lost: `hard` 7.88 against the linear teacher''s 6.68 (10 evaluation seeds), sinusoidal 3.15, Dryden 3.32, Neural-Fly 2.29 (the linear one 3.23, 3.77, 2.39); a student distilled from it (a kind file naming a copy of the teacher kind with this setting as imitation.expert; DAgger rounds that restarted the episodes) 7.94 in `hard`, 2.80, 2.92, 1.47 in the winds; 217 s for the teacher, 302 s with the student'
