"""Identification of the user's own arm from logged experiments (upstream of the robot description).

::

    PRIOR.toml (gravity, link lengths, torque limits, sensors)
        |
        +--> regressor.build_regressor     Y = d e / d pi of model (1), from build_model(symbolic=True)
        |        |
        |        +--> base.base_parameters        structural base parameters beta = E pi (QR)
        |        +--> excitation.design_excitation Fourier series optimised for cond(Y_b)  -> theta_ref
        |
    logs (CSV) --> log.read_log --> log.estimate_derivatives (zero-phase filter, cut-off from the log)
        |
        v
    estimate.identify   stacked Y_b beta = (0 | tau), checks, weighted LS, standard errors,
                        consistency.constrained_fit (cvxpy LMIs), null space nearest the prior
        |
        v
    RobotDescription (validated, A1) --> report (text, JSON, plot) --> ARM.toml for verify/tune/codegen

The package imports only :mod:`fjr_symbolic.robot`, :mod:`fjr_symbolic.model` and the shared
helpers; making logs by simulation (``fjr_symbolic.sim.excitation``) happens in the CLI,
the tests and the notebook.
"""

from fjr_symbolic.identify.base import BaseParameters, base_parameters
from fjr_symbolic.identify.consistency import Bound
from fjr_symbolic.identify.estimate import Identification, IdentifyOptions, condition_number, identify, validate
from fjr_symbolic.identify.excitation import (
                                              ExcitationDesign,
                                              ExcitationLimits,
                                              FourierExcitation,
                                              design_excitation,
                                              reference,
)
from fjr_symbolic.identify.log import Derivatives, ExperimentLog, estimate_derivatives, read_log
from fjr_symbolic.identify.regressor import (
                                              Regressor,
                                              build_regressor,
                                              linearity_residual,
                                              lumped_parameters,
                                              parameter_names,
                                              robot_from_lumped,
)

__all__ = ["BaseParameters", "Bound", "Derivatives", "ExcitationDesign", "ExcitationLimits", "ExperimentLog",
           "FourierExcitation", "Identification", "IdentifyOptions", "Regressor", "base_parameters",
           "build_regressor", "condition_number", "design_excitation", "estimate_derivatives", "identify",
           "linearity_residual", "lumped_parameters", "parameter_names", "read_log", "reference",
           "robot_from_lumped", "validate"]
