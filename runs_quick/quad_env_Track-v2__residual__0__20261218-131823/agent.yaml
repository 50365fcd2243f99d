mode: residual
action_high:
- 100.0
- 100.0
- 8.0
ctrl_dt: 0.02
residual_scale:
- 576.0
- 576.0
- 8.0
integral: true
observer_taus:
- 0.5
- 1.5
vz_bandwidth: 20.0
history: 0
privileged: false
guard: true
env_id: quad_env/Track-v2
env_kwargs: {}
actor: isotropic
estimate_columns:
- 26
- 32
obs_dim: 32
env_dim: 23
