"""swarmspec: a compiler for robot-swarm missions.

Pipeline (one module per stage): parser -> resolve -> lint (front end),
dfts -> game -> synth (strategy), refine (QP), codegen (controller module),
simulate -> monitor -> plots.
"""

__version__ = "0.1.0"
