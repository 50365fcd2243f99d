# SAC on the quad_env ids, in rl-baselines3-zoo's format: SB3's SAC defaults with the zoo's
# observation normalisation, a starting point for other SB3 algorithms (untuned; the benchmark's
# agents are PPO, agents/kinds/*.yml):
#   python -m rl_zoo3.train --algo sac --env quad_env/Track-v2 --gym-packages quad_env \
#       --conf-file agents/hyperparams/sac.yml
quad_env/Track-v2: &sac
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: true
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: [256, 256]
quad_env/Hover-v1: *sac
