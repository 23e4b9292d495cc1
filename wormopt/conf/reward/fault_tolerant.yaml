# the worst-case velocity over every single actuator failure [m/s] (docs/model.md §10; wormopt/model/objective.py)
objective: fault_tolerant
