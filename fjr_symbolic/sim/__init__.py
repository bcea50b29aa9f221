"""Firmware-rate closed-loop simulation (branch 2 of the data flow).

::

    Scenario (scenario.py)  --+
    RobotDescription, law   --+--> closed_loop.build_tick   one tick in SX: sensors.py -> law -> sat
                                  |                          -> RK4 of plant.py's (1) under ZOH -> z
                                  v
                              closed_loop.build_horizon     mapaccum over the run (never unrolled)
                                  |
                                  v
                              compiled.obtain               C + gcc + disk cache | interpreted
                                  |
                                  v
                              simulator.Simulator           .run -> SimResult, .run_batch -> BatchResult
                                                            (batch.py: map(B, 'thread'), buffers)
                                  |
                                  v
                              fjr_symbolic.metrics          the paper's indexes
"""

from fjr_symbolic.sim.closed_loop import (STATE_BLOCKS, StateLayout, build_horizon, build_tick, gain_names,
                                          gain_vector, plant_parameter_names, plant_parameters)
from fjr_symbolic.sim.compiled import Backend, LoadInfo
from fjr_symbolic.sim.scenario import Case, Scenario
from fjr_symbolic.sim.simulator import BatchResult, SimResult, Simulator, simulate

__all__ = ["STATE_BLOCKS", "Backend", "BatchResult", "Case", "LoadInfo", "Scenario", "SimResult", "Simulator",
           "StateLayout", "build_horizon", "build_tick", "gain_names", "gain_vector", "plant_parameter_names",
           "plant_parameters", "simulate"]
