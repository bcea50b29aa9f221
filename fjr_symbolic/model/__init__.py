"""The symbolic plant (1) of a flexible-joint robot, from any robot description.

Layout (imports flow down; this face re-exports)::

    plant.py        FJRModel (M, C, g, U_g, J_g, K, J, friction; U_c, tau_c, the right-hand side)
                    and the pieces every builder shares (Christoffel C, friction law, parameters, RK4 hold)
       |
       +--> planar.py       build_planar_model: a planar chain (closed-form gravity coefficients)
       +--> urdf.py         build_urdf_model: a URDF chain (adam for M and U_g, trigonometric A1 bound)
       +--> expressions.py  build_model_from_expressions: the user's own U_g(q) and M(q)
       |
    build.py        build_model: dispatches on the description; the parameter vector of a robot
    compare.py      compare_robots: robot A against robot B (fjr model --against): M(q), g(q) over
                    sampled q, the drive fields per joint
"""

from fjr_symbolic.model.build import build_model, parameter_fields, parameter_names, parameter_vector
from fjr_symbolic.model.compare import (
                                        DEFAULT_SAMPLES,
                                        DEFAULT_SEED,
                                        RobotComparison,
                                        compare_robots,
                                        sample_configurations,
)
from fjr_symbolic.model.expressions import build_model_from_expressions
from fjr_symbolic.model.planar import PLANAR_PARAM_FIELDS, build_planar_model, planar_gravity_coefficients
from fjr_symbolic.model.plant import (
    FJRModel,
    JgBoundMethod,
    coriolis_matrix,
    friction_torque,
    rk4_hold,
    robot_parameters,
    state_symbols,
)
from fjr_symbolic.model.urdf import DRIVE_PARAM_FIELDS, build_urdf_model, coriolis_vector, trig_bound

__all__ = ["DEFAULT_SAMPLES", "DEFAULT_SEED", "DRIVE_PARAM_FIELDS", "FJRModel", "RobotComparison", "compare_robots",
           "sample_configurations", "JgBoundMethod", "PLANAR_PARAM_FIELDS", "build_model",
           "build_model_from_expressions", "build_planar_model", "build_urdf_model", "coriolis_matrix",
           "coriolis_vector", "friction_torque", "parameter_fields", "parameter_names", "parameter_vector",
           "planar_gravity_coefficients", "rk4_hold", "robot_parameters", "state_symbols", "trig_bound"]
