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

    linear.LinearStep       the sampled closed loop linearised at its equilibrium (the package's
                            one linearisation)  -->  modes.modes / law_modes / modes_table
    compare.run_comparison  the paper's experiment: four laws, Tables 1-3, Figs. 2-9

Callers outside the branch import from this face.
"""

from fjr_symbolic.sim.closed_loop import (
    STATE_BLOCKS,
    StateLayout,
    build_horizon,
    build_tick,
    gain_names,
    gain_vector,
    plant_parameter_names,
    plant_parameters,
    resolution_vector,
    uses_ideal_sensors,
)
from fjr_symbolic.sim.compare import LAW_ORDER, PAPER_TABLES, TABLES, format_tables, run_comparison, write_plots
from fjr_symbolic.sim.compiled import Backend, BackendStatus, LoadInfo, backend_status
from fjr_symbolic.sim.linear import Linearisation, LinearStep, linear_step
from fjr_symbolic.sim.modes import Mode, check_matrices, law_modes, modes, modes_table, spectral_decay_rate
from fjr_symbolic.sim.plant import simulation_plant
from fjr_symbolic.sim.scenario import Case, Scenario
from fjr_symbolic.sim.sensors import encoder
from fjr_symbolic.sim.simulator import BatchResult, SimResult, Simulator, simulate

__all__ = ["LAW_ORDER", "PAPER_TABLES", "STATE_BLOCKS", "TABLES", "Backend", "BackendStatus", "BatchResult", "Case",
           "LinearStep", "Linearisation", "LoadInfo", "Mode", "Scenario", "SimResult", "Simulator", "StateLayout",
           "backend_status", "build_horizon", "build_tick", "check_matrices", "encoder", "format_tables",
           "gain_names", "gain_vector", "law_modes", "linear_step", "modes", "modes_table", "plant_parameter_names",
           "plant_parameters", "resolution_vector", "run_comparison", "simulate", "simulation_plant",
           "spectral_decay_rate", "uses_ideal_sensors", "write_plots"]
