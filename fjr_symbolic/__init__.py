"""fjr-workbench: symbolic design, verification, simulation, tuning and C generation for
proxy-based position control of flexible-joint robots (Sun et al. 2019, PBC-LSE (29)).

Data flows one way::

    experiment logs (CSV) + prior --> identify/ (uses robot, model) --> a robot file
                               |
                               v
    robot file (TOML) --> robot.RobotDescription          gains file --> gains.GainSet
       (or a URDF-backed one: robot_urdf, model_urdf)                         |
                               |                                              |
                               v                                              |
                     model.FJRModel  (plant (1): M, C, g, U_g, J_g, friction) |
                               |                                              |
                               v                                              |
            energy (q_bar (11), J_qbar (14), H (30), V (35), theta_d (51))     |
                               |                                              |
                               v                                              v
            laws (PBC-LSE (29), PBC (28), EGC (52), PID (53)) as named casadi.Functions
                               |
          +--------------------+-----------------------------+
          v                    v                             v
    verify/ (proof        sim/: Scenario -> closed loop    codegen/ (C from template
    obligations)          at 1 kHz; linear -> modes;       files, one fjr_params
                          metrics -> tune/ (study, space,  layout; target: PIL
                          objective, LMI certificate)      firmware, QEMU)
                               |                             |
                               +-------> pil.py <------------+   (sim's plant + the emulated target)

``checks`` (every input check) and ``defaults`` (the named default numbers) serve every
stage.  The three branches never import each other; ``pil`` (processor in the loop, which
needs both the simulator's plant and the target), ``cli``, ``report`` and ``interactive``
(the notebook panel) sit on top and reach the branches through their package faces.
"""

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, LawName, load_gains, paper_gains
from fjr_symbolic.model import FJRModel, build_model, build_model_from_expressions
from fjr_symbolic.robot import RobotDescription, load_robot
from fjr_symbolic.version import __version__

__all__ = ["FJRInputError", "FJRModel", "GainSet", "LawName", "RobotDescription", "build_model",
           "build_model_from_expressions", "load_gains", "load_robot", "paper_gains", "__version__"]
