# velocity per mean positive actuator power, v / P+ [m/J]
objective: speed_per_watt
