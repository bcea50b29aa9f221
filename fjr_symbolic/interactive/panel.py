"""The tuning panel: gain sliders, set point, disturbance and encoder switches, and the live figure.

Every change re-runs the compiled closed loop (:class:`fjr_symbolic.sim.Simulator`, one per
law x sensor model, built once and reused: only the gains, set point and disturbance inputs
change), recomputes the paper's indexes (section 5) and the slowest modes of the law's
sampled loop linearised at its equilibrium (51) (:func:`fjr_symbolic.linear.linearise`, the
loop built once per process by :func:`fjr_symbolic.linear.robot_loop`), puts the new data into
the existing lines and redraws the figure once.

The panel is an ordinary object, so the callback can be driven without a browser::

    panel = TuningPanel(robot, paper_gains(2), compare=LawName.PBC)
    panel.set("Kp[1]", 40.0)                 # what a slider move does
    panel.last_result, panel.indexes, panel.modes, panel.figure, panel.last_seconds
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import replace
from importlib import resources
from pathlib import Path

import ipywidgets as widgets
import numpy as np
from matplotlib.figure import Figure

from fjr_symbolic.checks import API
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, LawGains, LawName, load_gains, paper_gains, save_gains
from fjr_symbolic.interactive.controls import SliderSpec, gains_with, slider_specs, value_of
from fjr_symbolic.interactive.view import LAW_TITLES, PanelFigure, finite_run, indexes_html, modes_html
from fjr_symbolic.linear import linearise, robot_loop
from fjr_symbolic.metrics import RunMetrics
from fjr_symbolic.robot import RobotDescription, load_robot
from fjr_symbolic.sim import (
    Backend,
    Case,
    Mode,
    Scenario,
    SimResult,
    Simulator,
    gain_vector,
    modes,
    plant_parameters,
)
from fjr_symbolic.tune import Study, default_study_path, load_study, study_for_law

SET_POINT_RANGE = (-1.5, 1.5)
"""Range of the set-point sliders [rad]."""

ECHO_RTOL = 1e-12
"""A slider value this close (relative) to the panel's is the browser's round-off echo, not a move [-]."""


def shipped_tuned_gains_path() -> Path:
    """The tuned gains of the built-in robot (package data; the same file as ``tuning/paper_2dof_tuned_gains.toml``)."""
    return Path(str(resources.files("fjr_symbolic") / "data" / "gains" / "paper_2dof_tuned.toml"))


def _is_builtin(robot: RobotDescription) -> bool:
    """Whether ``robot`` is the built-in platform (same plant parameters, limits and sensors),
    whose tuned gains ship."""
    builtin = load_robot(None)
    return (robot.n == builtin.n and robot.sensors == builtin.sensors
            and np.array_equal(plant_parameters(robot), plant_parameters(builtin))
            and np.array_equal(robot.vector("torque_limit"), builtin.vector("torque_limit")))


def _study_for(robot: RobotDescription, law: LawName) -> Study | None:
    """The shipped study, for ``law``, when it is a study of a robot with as many joints."""
    study = load_study(default_study_path())
    if study.n != robot.n:
        return None
    try:
        return study_for_law(study, law)
    except FJRInputError:
        return None


SLIDER_STYLE = {"description_width": "72px"}
SLIDER_WIDTH = "390px"
"""Width of a slider row with its name and readout [CSS px]."""


def _slider(spec: SliderSpec, value: float) -> widgets.Widget:
    """A log or linear slider without a step: the browser's slider would otherwise snap the value to
    ``min + k step`` and send the snapped value back (55 -> 54.82 on a 0.01-decade grid from log10 5)."""
    layout = widgets.Layout(width=SLIDER_WIDTH)
    if spec.log:
        return widgets.FloatLogSlider(value=value, base=10, min=math.log10(spec.lower), max=math.log10(spec.upper),
                                      step=None, description=spec.key, readout_format=".4g", style=SLIDER_STYLE,
                                      layout=layout)
    return widgets.FloatSlider(value=value, min=spec.lower, max=spec.upper, step=None, description=spec.key,
                               readout_format=".4g", style=SLIDER_STYLE, layout=layout)


class TuningPanel:
    """Sliders over one law's gains with the closed loop re-simulated and redrawn on every change.

    Parameters
    ----------
    robot : RobotDescription
    gains : GainSet
        Start gains (and the gains of the comparison law and of the other laws, written
        back unchanged by the save button).
    law : LawName or str
        The law whose gains the sliders move (default PBC-LSE (29)).
    compare : LawName or str, optional
        A second law drawn dashed beside it, with its gains from ``gains`` (reset: the
        paper's; load: the tuned file's).
    study : Study, optional
        Slider ranges and log scales (default: the shipped study of the built-in robot,
        :func:`fjr_symbolic.tune.study_for_law` for another law, when the joint count fits).
    tuned : GainSet or path, optional
        What the load button loads (default: the shipped tuned gains when the robot is the
        built-in one; otherwise the file named in the panel's path box).
    qd : sequence of float, optional
        Start set point [rad] (default: ``fjr simulate``'s, the paper's 0.6, 0.5 rad, then steps of -0.1 rad).
    duration : float
        Simulated time of each run [s] (4 s, as ``fjr simulate``).
    backend : Backend
        Compiled C (cached) or CasADi's interpreter.
    mode_count : int
        Slowest modes shown per law.
    path : str
        Gains file the save button writes (and the load button reads when ``tuned`` is not given).
    """

    def __init__(self, robot: RobotDescription, gains: GainSet, law: LawName | str = LawName.PBC_LSE,
                 compare: LawName | str | None = None, study: Study | None = None,
                 tuned: GainSet | str | Path | None = None, qd: tuple[float, ...] | None = None,
                 duration: float = 4.0, backend: Backend | str = Backend.AUTO, mode_count: int = 4,
                 path: str = "panel_gains.toml") -> None:
        self.robot, self.law = robot, LawName(law)
        self.compare = LawName(compare) if compare is not None else None
        if self.compare is self.law:
            raise FJRInputError(API, "compare", f"is the tuned law {self.law.value}; choose another law")
        self.base = gains
        self.start = gains.for_law(self.law, robot.n)
        self.compare_gains = gains.for_law(self.compare, robot.n) if self.compare else None
        self.study = study if study is not None else _study_for(robot, self.law)
        if tuned is None and _is_builtin(robot):
            tuned = shipped_tuned_gains_path()
        self.tuned = tuned
        self.duration, self.backend, self.mode_count = float(duration), Backend(backend), int(mode_count)
        n = robot.n
        qd = tuple(qd) if qd is not None else tuple(round(0.6 - 0.1 * i, 10) for i in range(n))  # as fjr simulate
        self._base_scenario = Scenario(qd=qd, duration=self.duration)
        self._sims: dict[tuple[LawName, bool, Case], Simulator] = {}
        self._compare_cache: dict[tuple[object, ...], tuple[SimResult, RunMetrics, tuple[Mode, ...] | None]] = {}
        self._listeners: list[Callable[[TuningPanel], None]] = []
        self._hold = False

        self.specs = {s.key: s for s in slider_specs(self.law, self.start, self.study)}
        self.sliders: dict[str, widgets.Widget] = {
            key: _slider(spec, value_of(self.start, spec.gain, spec.joint)) for key, spec in self.specs.items()}
        for i in range(n):
            self.sliders[f"qd[{i + 1}]"] = widgets.FloatSlider(
                value=qd[i], min=SET_POINT_RANGE[0], max=SET_POINT_RANGE[1], step=None, description=f"qd[{i + 1}]",
                readout_format=".3f", style=SLIDER_STYLE, layout=widgets.Layout(width=SLIDER_WIDTH))
        self.disturbance = widgets.Checkbox(value=False, description="disturbance (case 2)", indent=False)
        self.encoders = widgets.Checkbox(value=robot.sensors is not None, description="encoder model", indent=False,
                                         disabled=robot.sensors is None)
        self.reset_button = widgets.Button(description="reset (paper)", tooltip="the paper's gains")
        self.load_button = widgets.Button(description="load tuned", tooltip="the tuned gains file")
        self.save_button = widgets.Button(description="save gains file")
        self.path = widgets.Text(value=path, description="gains file", style=SLIDER_STYLE,
                                 layout=widgets.Layout(width=SLIDER_WIDTH))
        self.status = widgets.HTML()
        self.view = PanelFigure(n, (self.law, self.compare) if self.compare else (self.law,))
        self.image = widgets.Image(format="png", layout=widgets.Layout(width="640px"))
        self.tables = widgets.HTML()
        self._values = {k: float(w.value) for k, w in self.sliders.items()}
        for key, w in self.sliders.items():
            w.observe(functools.partial(self._on_slider, key), names="value")
        for w in (self.disturbance, self.encoders):
            w.observe(self._on_change, names="value")
        self.reset_button.on_click(lambda _: self.reset())
        self.load_button.on_click(lambda _: self.load_tuned())
        self.save_button.on_click(lambda _: self.save())
        controls = widgets.VBox([widgets.HTML(f"<b>{LAW_TITLES[self.law]} gains</b>"),
                                 *(self.sliders[k] for k in self.specs),
                                 widgets.HTML("<b>run</b> (set point q_d [rad])"),
                                 *(self.sliders[f"qd[{i + 1}]"] for i in range(n)),
                                 self.disturbance, self.encoders,
                                 widgets.HBox([self.reset_button, self.load_button]), self.path, self.save_button,
                                 self.status], layout=widgets.Layout(min_width="400px", flex="0 0 auto"))
        self.widget = widgets.HBox([controls, widgets.VBox([self.image, self.tables])])
        self.last_results: dict[LawName, SimResult] = {}
        self.metrics: dict[LawName, RunMetrics] = {}
        self.modes: dict[LawName, tuple[Mode, ...] | None] = {}
        self.last_seconds = math.nan
        self.last_timings: dict[str, float] = {}
        self.png = b""
        self.update()

    # ------------------------------------------------------------------ state
    @property
    def figure(self) -> Figure:
        """The matplotlib Figure (Agg canvas) the image shows."""
        return self.view.figure

    @property
    def last_result(self) -> SimResult:
        """The last run of the tuned law."""
        return self.last_results[self.law]

    @property
    def indexes(self) -> RunMetrics:
        """The paper's indexes of the last run of the tuned law."""
        return self.metrics[self.law]

    def values(self) -> dict[str, float]:
        """Slider key -> value (gains and set point), as set by :meth:`set` or by a slider move."""
        return dict(self._values)

    def gains(self) -> LawGains:
        """The tuned law's gains the sliders show."""
        return gains_with(self.start, {k: self._values[k] for k in self.specs})

    def gain_set(self) -> GainSet:
        """The start gain set with the tuned law's (and the comparison law's) current gains."""
        changes: dict[str, LawGains] = {self.law.value: self.gains()}
        if self.compare is not None and self.compare_gains is not None:
            changes[self.compare.value] = self.compare_gains
        return replace(self.base, **changes)  # type: ignore[arg-type]

    def scenario(self) -> Scenario:
        """The run the panel shows: set point, case, sensors (``fjr simulate``'s defaults otherwise)."""
        n = self.robot.n
        return self._base_scenario.with_(
            qd=tuple(self._values[f"qd[{i + 1}]"] for i in range(n)),
            case=Case.DISTURBANCE if self.disturbance.value else Case.NOMINAL,
            ideal_sensors=not self.encoders.value)

    # ------------------------------------------------------------------ actions
    def set(self, key: str, value: float) -> None:
        """Move one slider (a gain ``"Kp[1]"``, ``"KH"`` or a set point ``"qd[1]"``), as a user would; redraws."""
        if key not in self.sliders:
            raise FJRInputError(API, key, f"is not a slider of the panel (sliders: {', '.join(self.sliders)})")
        self._put(key, float(value))

    def set_gains(self, gains: LawGains, compare: LawGains | None = None) -> None:
        """Put a whole gain set into the sliders (one redraw)."""
        gains.check_joints(self.robot.n)
        self._hold = True
        try:
            for key, spec in self.specs.items():
                self._put(key, value_of(gains, spec.gain, spec.joint))
            self.start = gains
            if compare is not None:
                compare.check_joints(self.robot.n)
                self.compare_gains = compare
        finally:
            self._hold = False
        self.update()

    def reset(self) -> None:
        """The reset button: the paper's gains (PAPER.md section 7) for the tuned and the comparison law."""
        paper = paper_gains(self.robot.n)
        self.set_gains(paper.for_law(self.law), paper.for_law(self.compare) if self.compare else None)
        self._say("paper's gains")

    def load_tuned(self) -> None:
        """The load button: the tuned gains (``tuned``, else the file in the path box)."""
        try:
            tuned = self.tuned if isinstance(self.tuned, GainSet) else load_gains(self.tuned or self.path.value)
            self.set_gains(tuned.for_law(self.law, self.robot.n),
                           tuned.for_law(self.compare, self.robot.n) if self.compare else None)
        except FJRInputError as exc:
            self._say(f"not loaded: {exc}", error=True)
            return
        self._say(f"loaded {tuned.source}")

    def save(self, path: str | Path | None = None) -> Path | None:
        """The save button: write the current gains as a gains file (atomically); returns the path."""
        target = Path(path if path is not None else self.path.value)
        try:
            save_gains(self.gain_set(), target)
        except FJRInputError as exc:
            self._say(f"not saved: {exc}", error=True)
            return None
        self._say(f"wrote {target}")
        return target

    def on_change(self, callback: Callable[[TuningPanel], None]) -> None:
        """Call ``callback(panel)`` after every redraw."""
        self._listeners.append(callback)

    # ------------------------------------------------------------------ the callback
    def _put(self, key: str, value: float) -> None:
        w = self.sliders[key]
        if key in self.specs:
            spec = self.specs[key].widened(value)
            if spec != self.specs[key]:
                self.specs[key] = spec
                lo, hi = (math.log10(spec.lower), math.log10(spec.upper)) if spec.log else (spec.lower, spec.upper)
                w.max, w.min = max(w.max, hi), min(w.min, lo)
        elif not w.min <= value <= w.max:
            raise FJRInputError(API, key, f"must be in [{w.min}, {w.max}] rad, got {value}")
        self._values[key] = value
        if w.value != value:
            w.value = value  # fires _on_slider: the value is already ours, so it redraws
        elif not self._hold:
            self.update()

    def _on_slider(self, key: str, change: dict) -> None:
        """A slider's value changed: ours (from :meth:`_put`), a user's move, or the browser's echo.

        The browser's log slider sends back ``10 ** log10(v)``, a round-off away from ``v``
        (55 -> 54.99999999999998): such an echo is not a move and leaves the exact value.
        """
        new, old = float(change["new"]), self._values[key]
        if new != old and abs(new - old) <= ECHO_RTOL * abs(old):
            return
        self._values[key] = new
        if not self._hold:
            self.update()

    def _on_change(self, _change: object) -> None:
        if not self._hold:
            self.update()

    def _simulator(self, law: LawName, scenario: Scenario) -> Simulator:
        key = (law, scenario.ideal_sensors, scenario.case)
        if key not in self._sims:
            self._sims[key] = Simulator(self.robot, law, scenario, backend=self.backend)
        return self._sims[key]

    def _run(self, law: LawName, gains: LawGains, scenario: Scenario) -> SimResult:
        sim = self._simulator(law, scenario)
        return sim.run(gains, qd=np.asarray(scenario.qd), disturbance=scenario.disturbance_input())

    def _modes(self, law: LawName, gains: LawGains, qd: tuple[float, ...]) -> tuple[Mode, ...] | None:
        """As :func:`fjr_symbolic.sim.law_modes`, but ``None`` where no unsaturated equilibrium exists."""
        dt = self._base_scenario.dt
        lin = linearise(robot_loop(self.robot, law), np.asarray(qd)[None], gain_vector(law, gains, self.robot.n)[None],
                        plant_parameters(self.robot)[None], dt, self.robot.vector("torque_limit"))
        return modes(lin.A[0], dt, lin.groups) if bool(lin.ok[0]) else None

    def update(self) -> None:
        """Re-run, re-measure and redraw (the callback of every slider and switch).

        :attr:`last_seconds` is the time of the whole callback, :attr:`last_timings` its parts
        (``simulate``, ``indexes`` (with the modes), ``draw`` (Agg render + PNG encode)) [s].
        """
        t0 = time.perf_counter()
        sc = self.scenario()
        gains = self.gains()
        result = self._run(self.law, gains, sc)
        results = {self.law: result}
        if self.compare is not None and self.compare_gains is not None:
            key = (sc.qd, sc.case, sc.ideal_sensors, self.compare_gains)
            if key not in self._compare_cache:
                res = self._run(self.compare, self.compare_gains, sc)
                self._compare_cache.clear()
                self._compare_cache[key] = (res, res.metrics(), self._modes(self.compare, self.compare_gains, sc.qd))
            results[self.compare] = self._compare_cache[key][0]
        t1 = time.perf_counter()
        self.last_results = results
        self.metrics = {self.law: result.metrics()}
        self.modes = {self.law: self._modes(self.law, gains, sc.qd)}
        if self.compare in results:
            _, self.metrics[self.compare], self.modes[self.compare] = self._compare_cache[key]
        t2 = time.perf_counter()
        sensors = "encoders" if not sc.ideal_sensors else "exact state"
        self.view.show(self.last_results, f"{self.robot.name}: {sc.case.value}, q_d = "
                                          f"{', '.join(f'{v:.3f}' for v in sc.qd)} rad, {sensors}")
        self.tables.value = indexes_html(self.metrics) + modes_html(self.modes, self.mode_count)
        diverged = [LAW_TITLES[law] for law, r in self.last_results.items() if not finite_run(r)]
        if diverged:
            self._say(f"the closed loop diverged ({', '.join(diverged)}): indexes are NaN", error=True)
        elif "diverged" in self.status.value:
            self._say("the closed loop is finite again")
        self.png = self.view.png()
        self.image.value = self.png
        t3 = time.perf_counter()
        self.last_seconds = t3 - t0
        self.last_timings = {"simulate": t1 - t0, "indexes": t2 - t1, "draw": t3 - t2}
        for callback in self._listeners:
            callback(self)

    def _say(self, text: str, error: bool = False) -> None:
        import html
        colour = "#b00" if error else "#060"
        self.status.value = f"<span style='color:{colour}'>{html.escape(text)}</span>"

    def _repr_mimebundle_(self, **kwargs: object) -> dict | None:
        """Display the panel's widget in a notebook."""
        return self.widget._repr_mimebundle_(**kwargs)


def tuning_panel(robot: RobotDescription, gains: GainSet | None = None, law: LawName | str = LawName.PBC_LSE,
                 **options: object) -> TuningPanel:
    """The tuning panel of ``law`` on ``robot`` (gains default: the paper's); options as :class:`TuningPanel`."""
    return TuningPanel(robot, gains if gains is not None else paper_gains(robot.n), law, **options)  # type: ignore[arg-type]
