"""Reports from finished runs: Tables 3 and 4, the speed-energy fronts, the methods comparison and `wormopt runs`."""
