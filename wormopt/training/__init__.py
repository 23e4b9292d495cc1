"""MaskablePPO training of placement and paper policies: the run, its callbacks, resume points and evaluation."""
