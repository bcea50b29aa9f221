"""fjr-workbench: symbolic design, verification, simulation, tuning and C generation for
proxy-based position control of flexible-joint robots (Sun et al. 2019, PBC-LSE (29)).

Data flows one way (imports flow down; branches never import each other; no cycle, not
even through an import inside a function -- ``tests/test_layering.py``)::

    experiment logs (CSV) + a prior robot file --> identify/ --> a robot file
                                                     |
    robot file (TOML, planar or URDF-backed) --> robot/  (drives, planar, urdf; Robot, load_robot)
                                                     |
                                                     v
                                     model/  plant (1): FJRModel (planar, URDF, expressions)
                                                     |
                                                     v
            energy  q_bar (11), J_qbar (14), H (30), V (35), theta_d (51)      gains file --> gains
                                                     |                              |
                                                     v                              v
            laws/   PBC-LSE (29), PBC (28), EGC (52), PID (53) as named casadi.Functions
                                                     |
            linear/ the closed loop linearised at its equilibrium (exact ZOH; modes,
                    certificate and the sampled-data obligation all read it)
                                                     |
          +-------------------------+----------------+----------------------+
          v                         v                                       v
    verify/ (proof         sim/: Scenario -> closed loop at 1 kHz       codegen/ (C text only:
    obligations,           -> SimResult; modes; metrics                 templates, one fjr_params
    sampled-data loop)            |                                     layout, kernels)
                                  v                                         |
                           tune/: study, space, objective, LMI              |
                           certificate, optimiser, cluster, robustness      |
                                  |                                         |
                                  +-----------> target/ <-------------------+
                                                (host harness, firmware, QEMU session,
                                                 target cost, PIL: sim's plant + the board)

    on top: cli/ (the fjr command), report/ (fjr report), interactive/ (the notebook panel)

``checks`` (every input check), ``defaults`` (the named default numbers), ``errors``,
``fileio``, ``functions`` (named casadi.Functions) and ``version`` are the ground floor and
serve every stage.  Callers outside a package import from its face (``fjr_symbolic.sim``,
``fjr_symbolic.target``, ...), never from a sibling's files.
"""

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, LawName, load_gains, paper_gains
from fjr_symbolic.model import FJRModel, build_model, build_model_from_expressions
from fjr_symbolic.robot import RobotDescription, load_robot
from fjr_symbolic.version import __version__

__all__ = ["FJRInputError", "FJRModel", "GainSet", "LawName", "RobotDescription", "build_model",
           "build_model_from_expressions", "load_gains", "load_robot", "paper_gains", "__version__"]
