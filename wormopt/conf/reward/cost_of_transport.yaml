# minus the cost of transport P+ / (M g v) [-] (MODEL.md 9); a worm that does not advance scores -COT_CAP
objective: cost_of_transport
