mode: direct
action_high:
- 100.0
- 100.0
- 8.0
ctrl_dt: 0.02
residual_scale:
- 576.0
- 576.0
- 8.0
integral: false
observer_taus: []
vz_bandwidth: 20.0
history: 0
privileged: false
guard: false
env_id: quad_env/Track-v2
env_kwargs: {}
actor: odd_isotropic
estimate_columns:
- 23
- 23
obs_dim: 23
env_dim: 23
