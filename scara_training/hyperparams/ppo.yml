# RL Zoo hyper-parameters (rl_zoo3 format) for PPO on scara-gym's ids (see sac.yml for the command).
Scara-Residual-v0: &residual
  n_timesteps: 20000
  policy: 'MlpPolicy'
  n_envs: 1
  n_steps: 1024
  batch_size: 64
  learning_rate: 0.0003
  gamma: 0.95
  policy_kwargs: "dict(net_arch=[64, 64])"
  env_kwargs:
    window: 3.0
  env_wrapper:
    - scara_training.residual.PathPool:
        n_paths: 32
        path_seed: 1000
  callback:  # torch on one thread (scara_training.zoo: 34 s instead of 7 min 16 s for the SAC line here)
    - scara_training.zoo.OneTorchThread

Scara-Track-v0:
  <<: *residual
  env_kwargs:  # the residual task's period and reward (scara_policies.residual_env.TASK_DEFAULTS)
    window: 3.0
    control_dt: 0.01
    position_scale: 0.001
    orientation_scale: 0.01
    reward_weights: {position: 1.0, orientation: 0.2, effort: 0.02}
