"""The closed loop linearised at its equilibrium, below the branches (sim, tune and verify all use it).

::

    controller model (numeric) --+
    plant (1) (symbolic params)  --+--> loop.build_loop       one CasADi Function: the equilibrium
    law (LawSpec or a builder)   --+    (robot_loop: cached)  equations at rest and their Jacobian,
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

    the LQR's design (lqr.py): Q, R --> plant (1) linearised at (q_d, theta_d), viscous friction,
    exact ZOH --> scipy.linalg.solve_discrete_are --> L (law_parameters: what the simulator,
    the linearisation and the C generator give the law Function)

This package imports only model, laws, energy, gains, functions and robot.
"""

from fjr_symbolic.linear.loop import LOOP_OUTPUTS, LinearLoop, build_loop, robot_loop
from fjr_symbolic.linear.lqr import discrete_plant, law_parameters, lqr_gain, plant_matrices
from fjr_symbolic.linear.plant import FAR_SPEED, plant_forces, viscous_matrices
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
           "discrete_plant", "exact_zoh", "largest_stable_dt", "law_parameters", "linearise", "lqr_gain",
           "plant_forces", "plant_matrices", "robot_loop", "spectral_radius", "static_torque_gain",
           "viscous_matrices"]
