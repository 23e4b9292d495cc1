# docs/model.md sections 2 and 4.
dt: 1.0e-4          # time step [s]; semi-implicit Euler is unstable above about 2.2e-4 s with the default gains
warmup_cycles: 6    # gait periods before measuring
measure_cycles: 4   # gait periods averaged for the steady-state velocity
trajectory_hz: 100  # sample rate of recorded trajectories [Hz]
threads: null       # numba threads; null = all cores
steady: fixed       # steady state: fixed (warm-up + measured window, the reference) or detect (per configuration)
steady_rtol: 3.0e-4 # detector: relative tolerance on the cycle-to-cycle velocity change [-]
steady_atol: 1.0e-7 # detector: absolute tolerance [m/s]
