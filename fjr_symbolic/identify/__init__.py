"""Identification of the user's own arm from logged experiments (upstream of the robot description).

::

    PRIOR.toml (planar: gravity, link lengths, torque limits, sensors;
        |       URDF: the chain's geometry, joint limits, torque limits, sensors)
        |
        +--> parameters.build_regressor    Y linear in the lumped parameters pi:
        |        |                         planar: regressor.py, d e / d pi of build_model(symbolic=True)
        |        |                         URDF:   urdf_regressor.py, Pinocchio's link regressor + the drives
        |        +--> base.base_parameters        structural base parameters beta = E pi (pivoted QR)
        |        +--> excitation.design_excitation Fourier series optimised for cond(Y_b)  -> theta_ref
        |
    logs (CSV) --> log.read_log --> log.estimate_derivatives (zero-phase filter, cut-off from the log)
        |
        v
    estimate.identify   stacked Y_b beta = (0 | tau), checks, weighted LS, standard errors,
                        consistency.constrained_fit (cvxpy LMIs), null space nearest the prior
        |
        v
    Robot (validated, A1) --> report (text, JSON, plot)
        |
        v
    robot_file.identified_files   ARM.toml (+ ARM.urdf for a URDF prior: urdf_file.py) with the
                                  [identification] table, for verify/tune/codegen

The package imports only :mod:`fjr_symbolic.robot`, :mod:`fjr_symbolic.model` and the shared
helpers (and Pinocchio, inside the URDF regressor); making logs by simulation
(``fjr_symbolic.sim.excitation``) happens in the CLI, the tests and the notebook.
"""

from fjr_symbolic.identify.base import BaseParameters, base_parameters
from fjr_symbolic.identify.consistency import Bound, bound_error, bound_names
from fjr_symbolic.identify.estimate import Identification, IdentifyOptions, condition_number, identify, validate
from fjr_symbolic.identify.excitation import (
                                              ExcitationBounds,
                                              ExcitationDesign,
                                              ExcitationLimits,
                                              FourierExcitation,
                                              design_excitation,
                                              excitation_bounds,
                                              reference,
)
from fjr_symbolic.identify.log import Derivatives, ExperimentLog, estimate_derivatives, read_log
from fjr_symbolic.identify.parameters import (
                                              AnyRegressor,
                                              build_regressor,
                                              lumped_parameters,
                                              parameter_unit,
                                              regressor_residual,
                                              robot_from_lumped,
)
from fjr_symbolic.identify.regressor import Regressor, linearity_residual, parameter_names
from fjr_symbolic.identify.urdf_regressor import UrdfRegressor, urdf_parameter_names

__all__ = ["AnyRegressor", "BaseParameters", "Bound", "Derivatives", "ExcitationBounds", "ExcitationDesign",
           "ExcitationLimits", "ExperimentLog", "FourierExcitation", "Identification", "IdentifyOptions",
           "Regressor", "UrdfRegressor", "base_parameters", "bound_error", "bound_names", "build_regressor",
           "condition_number", "design_excitation", "estimate_derivatives", "excitation_bounds", "identify",
           "linearity_residual", "lumped_parameters", "parameter_names", "parameter_unit", "read_log", "reference",
           "regressor_residual", "robot_from_lumped", "urdf_parameter_names", "validate"]
