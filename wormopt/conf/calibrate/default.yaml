# wormopt calibrate: what to fit and how (wormopt/config/calibrate.py).
params: [gait.f, gait.a, gait.dphi]  # continuous parameters: gait.*, any dynamics scalar (dynamics.k, ...)
options: []                          # categorical model options, e.g. [dynamics.inactive, dynamics.masked_as]
bounds:                              # search box per parameter [low, high]; keys not listed get a default box
  gait:
    f: [0.3, 4.0]     # gait frequency [Hz]
    a: [0.05, 0.6]    # deformation coefficient [-]
    dphi: [0.05, 3.14]  # phase difference [rad]
method: scipy     # scipy: options enumerated, bounded Nelder-Mead per combination; optuna: TPE sampler over both
max_evals: 60     # loss evaluations per option combination (scipy) or in all (optuna)
xtol: 1.0e-3      # scipy: converged simplex size, parameters scaled to [0, 1] over their bounds
ftol: 1.0e-6      # scipy: converged loss change
