"""Co-design (docs/codesign.md): the placement of the actuators and the gait chosen together, within the actuators'
limits, under any objective; and recovery, the gait re-tuned for a placement with a failed actuator.

Above the simulator and the searches, below the runs layer: ``wormopt codesign`` is
:func:`wormopt.codesign.outcome.codesign` as a run.
"""
