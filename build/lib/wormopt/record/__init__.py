"""The run record: what a run is and how far it got, read and written in one place.

``files`` writes atomically with normal permissions; ``settings`` names a run's configuration and
setting; ``record`` is the typed, versioned ``result.json``; ``life`` owns a run's life cycle (lock,
signals, final status); ``index`` lists where runs live, so nothing walks folders it was not given.
Everything above (training, search, the Hydra tasks, the report) goes through this package.
"""
