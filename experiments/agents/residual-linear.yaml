# A recorded training configuration: its agent kind and the settings it changes (the kind's
# resolved setting: quad-env train --kind <kind> --print-config); result: what it measured.
# Train: quad-env train --config experiments/agents/residual-linear.yaml
# Train and evaluate: quad-env experiments experiments/agents/residual-linear.yaml --seeds 5
kind: residual
env_id: quad_env/Track-v1
scenario: randomized
total_timesteps: 507904
residual_scale:
- 576.0
- 576.0
- 8.0
observer_taus:
- 1.5
estimate_differences: false
base: linear_error
residual_penalty: 0.1
guard: false
log_std_init: -1.5
eval_freq: 0
checkpoint_freq: 0
ppo:
  use_sde: false
result:
  what: linear map on the 1.5 s estimate, zero start (the structured default)
  base: law
  seeds: '1'
  nominal: '0.03'
  hard: 60.4 (1/10 failed)
  result: learned cross terms; lost to the isotropic actor
