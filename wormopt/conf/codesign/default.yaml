# wormopt codesign: what is designed and how (wormopt/config/codesign.py; docs/codesign.md says why each default).
free: [gait.dphi, gait.f, gait.a]  # design variables: gait.* or any dynamics scalar (dynamics.k, ...)
bounds:                            # the actuators' limits: a box per free key [low, high]
  gait:
    a: [0.05, 0.6]      # strain amplitude [-]: calibration's box (a segment shortens to 0.4 L0 at most)
    f: [0.3, 4.0]       # gait frequency [Hz]: calibration's box, 4 Hz standing in for the actuator bandwidth
    dphi: [0.05, 6.2332]  # phase difference [rad]: (0, 2 pi), 0.05 inside each end (both ends: no travelling wave)
method: nested      # nested: CMA-ES, the best placement per point; joint: TPE over both; ga: pymoo's; fixed; grid
grid: [16, 8, 8]    # grid (the truth): values per free key, both ends of its box included, times every configuration
gaits: 160          # nested: points after the start (the last generation may overrun)
scan: 32            # nested: the first of them a Sobol scan of the box, CMA-ES from its best
sigma0: 0.2         # nested: CMA-ES's initial step from the scan's best, the box scaled to [0, 1]
candidates: 8       # nested, then: placements whose own gait is polished (docs/codesign.md)
polish: 96          # nested: (placement, point) pairs per polished placement (0: no polish)
trials: 400         # joint, ga: (placement, point) pairs the optimiser asks for
pop_size: 20        # ga: population of pymoo's mixed-variable GA
inner: greedy       # nested, constraint over oracle.limit: the search per point (classical, or policy)
inner_evaluations: 200  # its cap of evaluations per point
placement: null     # a fixed placement (e.g. ....XXXXX..): only the free keys are designed
failed: null        # recovery: this 1-based segment of the fixed placement has failed
