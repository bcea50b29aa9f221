"""The sensor model of the firmware loop: encoder quantisation and differenced velocities.

Positions are quantised to the nearest encoder count (a mid-tread quantiser,
``res * floor(x / res + 1/2)``, ``res = 2 pi / counts_per_rev``; rounding instead of the
counter's floor avoids a bias of half a count).  Velocities are backward differences of
the quantised positions over one control period, optionally low-passed by a first-order
filter of time constant ``T_f`` discretised by backward Euler::

    v_raw[k] = (x_m[k] - x_m[k-1]) / dt
    v[k]     = v[k-1] + a (v_raw[k] - v[k-1]),     a = dt / (T_f + dt)     (a = 1 for T_f = 0)

The memory (previous quantised position, previous filtered velocity) is part of the
closed-loop state (:mod:`fjr_symbolic.sim.closed_loop`); at t = 0 it holds the quantised
initial position and zero velocity (the arm starts at rest).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


@dataclass(frozen=True, eq=False)
class Measurement:
    """What the controller reads at one tick and the updated sensor memory."""

    position: ca.SX
    """Quantised position [rad]."""
    velocity: ca.SX
    """Differenced (and filtered) velocity [rad/s]."""
    memory_position: ca.SX
    """Quantised position stored for the next difference [rad]."""
    memory_velocity: ca.SX
    """Filtered velocity stored for the next tick [rad/s]."""


def quantise(x: ca.SX, resolution: ca.SX) -> ca.SX:
    """Nearest encoder count, ``resolution * floor(x / resolution + 1/2)`` [rad] (ties round up)."""
    return resolution * ca.floor(x / resolution + 0.5)


def encoder(x: ca.SX, resolution: ca.SX, prev_position: ca.SX, prev_velocity: ca.SX,
            dt: ca.SX, filter_tc: ca.SX, quantised: bool = True) -> Measurement:
    """One tick of an encoder channel: quantise, difference, low-pass.

    Parameters
    ----------
    x : SX
        True position [rad].
    resolution : SX
        Encoder step 2 pi / counts [rad].
    prev_position, prev_velocity : SX
        Sensor memory from the previous tick [rad], [rad/s].
    dt : SX
        Control period [s].
    filter_tc : SX
        Low-pass time constant T_f [s] (0 = raw differences).
    quantised : bool
        False skips the quantiser (differencing and filter kept): for linearisations,
        since the quantiser's derivative is 0 almost everywhere.
    """
    xm = quantise(x, resolution) if quantised else x
    raw = (xm - prev_position) / dt
    a = dt / (filter_tc + dt)
    v = prev_velocity + a * (raw - prev_velocity)
    return Measurement(position=xm, velocity=v, memory_position=xm, memory_velocity=v)


def initial_memory(x0: ca.SX | ca.MX, resolution: ca.SX | ca.MX, ideal: bool) -> tuple:
    """Sensor memory at t = 0 (quantised initial position unless ideal, zero velocity)."""
    pos = x0 if ideal else resolution * ca.floor(x0 / resolution + 0.5)
    return pos, 0 * x0
