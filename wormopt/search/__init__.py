"""Classical search over configurations: a problem that counts its cost, methods, and a runner.

``search(problem, method_conf, seed) -> SearchResult`` (wormopt.search.result); problems from
``velocity_problem(model, constraint, max_evaluations)`` (wormopt.search.problem).
"""
