# v - lambda P+ [m/s], lambda in m/s per W. With the default model (full oracle, sim defaults):
# - lambda = 0.213 is where the fastest 5-actuator configuration (.....XXXX.X, 0.0663 m/s, 0.347 W) stops
#   being the best of budget 5: above it ..X.XXX.X.. (0.0600 m/s, 0.318 W) wins, 10 % slower for 9 % less power;
# - lambda = 0.086 is where full activation (0.1214 m/s, 0.506 W) stops being the best of all configurations;
# - lambda > 0.248 (the largest v / P+, XXXXXXXXX..) makes standing still best of all.
# 0.22 sits just above the first switch and below the last: energy changes the choice under a budget and
# without one (XXXXXXXXX.., 0.1152 m/s, 0.464 W) while moving still pays.
objective: speed_minus_power
weight: 0.22
