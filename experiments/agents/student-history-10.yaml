# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/student-history-10.yaml
# Train and evaluate: quad-env experiments experiments/agents/student-history-10.yaml --seeds 5
kind: student
actor:
  history: 10
result:
  what: the student with a 10-step measurement history instead of 4 (its teacher the kind's)
  base: '`kalman`'
  seeds: '1'
  nominal: '0.01'
  hard: '7.90 ± 1.31'
  result: 'lost: level with the kind (`hard` 7.90 against 7.99, sinusoidal 2.69 against 2.72, Dryden 2.96 against 3.00 cm on 10 evaluation seeds), the regression''s error 1.54e-3 against 1.69e-3 after the last round; 218 s with its teacher'
