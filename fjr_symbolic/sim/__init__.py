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

    fjr_symbolic.linear     the sampled closed loop linearised at its equilibrium (the package's
                            one linearisation, below the branches)  -->  modes.modes / law_modes / modes_table
    compare.run_comparison  the paper's experiment: four laws (or any list), Tables 1-3, Figs. 2-9;
                            orderings: the hardware's ordering of the laws per index beside the
                            simulation's
    side_by_side            every law beside the others from the comparison's JSON: tables, plain words
    ablation.run_ablation   PBC-LSE vs PBC at the same proxy gains, K_H, rho -> 0, with modes

Callers outside the branch import from this face.
"""

from fjr_symbolic.laws import gain_names, gain_vector
from fjr_symbolic.sim.ablation import (
    AblationRow,
    Variant,
    ablation_json,
    ablation_variants,
    format_ablation,
    mode_name,
    modes_json,
    run_ablation,
)
from fjr_symbolic.sim.closed_loop import (
    STATE_BLOCKS,
    StateLayout,
    build_horizon,
    build_tick,
    plant_parameters,
    plant_step,
    reads_exact_state,
    resolution_vector,
    uses_ideal_sensors,
    velocity_filter,
)
from fjr_symbolic.sim.compare import (
    LAW_ORDER,
    PAPER_TABLES,
    TABLES,
    disturbance_fidelity,
    format_changes,
    format_orderings,
    format_tables,
    ordering,
    orderings,
    pairs_as_on_hardware,
    run_comparison,
    table3_changes,
    write_plots,
)
from fjr_symbolic.sim.compiled import Backend, BackendStatus, LoadInfo, backend_status
from fjr_symbolic.sim.excitation import PDGains, read_reference, rehearse
from fjr_symbolic.sim.modes import (
    Mode,
    check_matrices,
    largest_stable_period,
    law_modes,
    modes,
    modes_table,
    spectral_decay_rate,
)
from fjr_symbolic.sim.plant import simulation_plant
from fjr_symbolic.sim.scenario import Case, Disturbance, Scenario
from fjr_symbolic.sim.sensors import encoder
from fjr_symbolic.sim.side_by_side import plain_words, side_by_side_markdown
from fjr_symbolic.sim.simulator import BatchResult, SimResult, Simulator, simulate

__all__ = ["LAW_ORDER", "PAPER_TABLES", "STATE_BLOCKS", "TABLES", "AblationRow", "Backend", "BackendStatus",
           "BatchResult", "Case", "Disturbance", "LoadInfo", "Mode", "PDGains",
           "Scenario", "SimResult", "Simulator", "StateLayout", "Variant", "ablation_json", "ablation_variants",
           "backend_status", "build_horizon", "build_tick", "check_matrices", "disturbance_fidelity", "encoder",
           "format_ablation", "format_changes", "format_orderings", "format_tables", "gain_names", "gain_vector",
           "largest_stable_period", "law_modes", "mode_name", "modes", "modes_json", "modes_table", "ordering",
           "orderings", "pairs_as_on_hardware", "plain_words",
           "plant_parameters", "plant_step", "read_reference", "reads_exact_state", "rehearse", "resolution_vector",
           "run_ablation", "run_comparison", "side_by_side_markdown", "simulate", "simulation_plant",
           "spectral_decay_rate", "table3_changes",
           "uses_ideal_sensors", "velocity_filter", "write_plots"]
