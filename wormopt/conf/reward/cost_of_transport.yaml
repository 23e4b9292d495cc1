# minus the cost of transport P+ / (M g v) [-] (docs/model.md §9); a worm that does not advance scores -COT_CAP
objective: cost_of_transport
