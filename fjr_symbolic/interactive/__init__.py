"""Notebook tuning that feels live: gain sliders with the step response, indexes and modes redrawn.

::

    controls.py   the sliders' meaning: one scalar of a law's gains each, ranged by the study
                  (fjr_symbolic.tune), and the slider values back into the validated gains
    view.py       the figure (q_i and tau_m,i against time, Agg canvas, lines updated in place)
                  and the tables (the paper's indexes, saturation share, slowest modes)
    panel.py      TuningPanel: ipywidgets sliders, switches and buttons; every change re-runs the
                  compiled simulator (fjr_symbolic.sim) and redraws; tuning_panel() builds one

Like cli/ and report/ this sits on top: it imports the simulation and tuning faces, never
verify or codegen.  Needs the ``nb`` extra (ipywidgets)::

    from fjr_symbolic import load_robot
    from fjr_symbolic.interactive import tuning_panel
    tuning_panel(load_robot(None), compare="pbc")
"""

from fjr_symbolic.interactive.controls import SliderSpec, gains_with, slider_specs
from fjr_symbolic.interactive.panel import TuningPanel, shipped_tuned_gains_path, tuning_panel
from fjr_symbolic.interactive.view import PanelFigure, indexes_html, modes_html

__all__ = ["PanelFigure", "SliderSpec", "TuningPanel", "gains_with", "indexes_html", "modes_html",
           "shipped_tuned_gains_path", "slider_specs", "tuning_panel"]
