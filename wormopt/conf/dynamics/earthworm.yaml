# docs/model.md §3 (the study's Table 1). Values shown for reference; the schema holds the same defaults.
n_segments: 11
L0: 0.0385   # segment rest length [m]
beta: 5      # radial coefficient [-]
m: 0.07      # mass of every body [kg]
g: 9.8       # gravity [m/s^2]
k: 205       # stiffness [N/m]
c: 0.1       # damping [N s/m]
mu: 0.4      # friction coefficient [-]
Kp: 2043     # proportional gain [N/m]
Kd: 158.9    # derivative gain [N s/m]
inactive: locked     # non-activated actuator: locked (holds L0) or passive (no force)
masked_as: inactive  # masked segment: inactive (as above) or passive (a failed actuator)
friction_segment: own  # docs/model.md §8: segment whose length sets a mass's radial factor: own, prev or mean
idle_gain: 1.0         # docs/model.md §8: gain of a locked non-activated actuator, 0 (passive) .. 1 (locked)
