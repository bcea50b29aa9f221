"""The closed loop linearised at its equilibrium, below the branches (sim, tune and verify all use it).

::

    controller model (numeric) --+
    plant (1) (symbolic params)  --+--> loop.build_loop       one CasADi Function: the equilibrium
    law (LawName or a builder)   --+    (robot_loop: cached)  equations at rest and their Jacobian,
                                                              plant (1) with viscous friction, the
                                                              law's Jacobians, q_bar(theta) by (14)
                                            |
                                            v
    N columns of (q_d, gains, plant) --> sampled.linearise   Newton for the equilibria, exact ZOH
                                            |                (expm), the tick map A (ideal sensors,
                                            v                or the encoders' differences + filter)
                                        Linearisation  -->  sim.modes (modes, participation),
                                                            tune.certificate (LMI over the A_i),
                                                            verify.sampled (spectral radius vs dt,
                                                            continuous_matrix, static_torque_gain)

This package imports only model, laws, energy, gains, functions and robot.
"""

from fjr_symbolic.linear.loop import FAR_SPEED, LOOP_OUTPUTS, LinearLoop, build_loop, robot_loop, viscous_matrices
from fjr_symbolic.linear.sampled import (
    Linearisation,
    continuous_matrix,
    exact_zoh,
    largest_stable_dt,
    linearise,
    spectral_radius,
    static_torque_gain,
)

__all__ = ["FAR_SPEED", "LOOP_OUTPUTS", "LinearLoop", "Linearisation", "build_loop", "continuous_matrix",
           "exact_zoh", "largest_stable_dt", "linearise", "robot_loop", "spectral_radius", "static_torque_gain",
           "viscous_matrices"]
