"""Tomei's PD with constant gravity compensation, written by a user to the law-file contract.

P. Tomei, "A simple PD controller for robots with elastic joints", IEEE TAC 36(10), 1991:

    tau = Kp (theta_d - theta) - Kd dtheta + g(q_d),   theta_d = q_d + K^-1 g(q_d)

The workbench ships this law as ``pd_cgc``; this file is the same law from the outside, to show
the contract (docs/guide/law-file.md): ``GAINS`` names the gains (a per-joint vector each, in the
gains file's table ``[my_tomei]``), ``law(model, s)`` returns the motor torque as an n x 1
casadi.SX of the signals ``s`` and the robot's ``model``.
"""

GAINS = ("Kp", "Kd")
TITLE = "Tomei (1991) PD with constant gravity compensation, a user's transcription"


def law(model, s):
    g_d = model.at(model.g, q=s.qd)          # g(q_d): the model's gravity at the set point
    theta_d = s.qd + g_d / model.K            # the motor set point (51)
    return s.gains["Kp"] * (theta_d - s.theta) - s.gains["Kd"] * s.dtheta + g_d
