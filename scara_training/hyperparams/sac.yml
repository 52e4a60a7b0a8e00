# RL Zoo hyper-parameters (rl_zoo3 format) for SAC on scara-gym's ids:
#   python -m rl_zoo3.train --algo sac --env Scara-Residual-v0 --gym-packages scara_gym \
#       --conf-file scara_training/hyperparams/sac.yml
# The algorithm's settings and budget of scara-train's defaults (scara_training.config) on the env ids' own defaults
# (Scara-Residual-v0: the residual on inverse dynamics, no history; scara-train's defaults add the shipped method's
# adaptive base, history 4, sigma_p 0.2 mm and torque delay: env_kwargs base, history, position_scale, torque_delay);
# training paths and payloads through the same wrapper scara-train uses (scara_training.residual.PathPool: a pool of
# random paths, payloads per episode).
Scara-Residual-v0: &residual
  n_timesteps: 20000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  buffer_size: 200000
  batch_size: 256
  gamma: 0.95
  learning_starts: 2000
  policy_kwargs: "dict(net_arch=[64, 64])"
  env_kwargs:
    window: 3.0
  env_wrapper:
    - scara_training.residual.PathPool:
        n_paths: 32
        path_seed: 1000
  callback:  # torch on one thread (scara_training.zoo: 34 s instead of 7 min 16 s for the SAC line here)
    - scara_training.zoo.OneTorchThread

# RL from scratch: torques directly (a = τ/τ_max) at the residual's period
Scara-Track-v0:
  <<: *residual
  env_kwargs:  # the residual task's period and reward (scara_policies.residual_env.TASK_DEFAULTS)
    window: 3.0
    control_dt: 0.01
    position_scale: 0.001
    orientation_scale: 0.01
    reward_weights: {position: 1.0, orientation: 0.2, effort: 0.02}
