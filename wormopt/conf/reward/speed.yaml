# the steady-state velocity itself [m/s] (wormopt/model/objective.py)
objective: speed
