"""The panel's figure and tables, without widgets: built once, then only their data change.

:class:`PanelFigure` owns one matplotlib :class:`~matplotlib.figure.Figure` on an Agg canvas
(no pyplot, no GUI backend) with two axes, link positions q_i and applied motor torques
tau_m,i against time, one line per law and joint (the comparison law dashed) and q_d
dotted.  :meth:`PanelFigure.show` sets the lines' data and rescales; :meth:`PanelFigure.png`
draws the canvas and encodes it (what the browser receives).  :func:`indexes_html` and
:func:`modes_html` are the tables beside it: the paper's indexes per joint (section 5,
Tables 1-3), the saturation share, and the slowest modes of each law's linearised loop.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Mapping, Sequence
from typing import cast

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from fjr_symbolic.gains import LawName
from fjr_symbolic.metrics import RunMetrics
from fjr_symbolic.sim import Mode, SimResult

MIN_FILL = 0.3
"""The y-limits of an axes are recomputed when its data fill less than this share of them [-]."""

HEADROOM = 0.15
"""New y-limits leave this share of the data's span free above and below [-] (fewer re-renders of the axes)."""

PNG_COMPRESSION = 1
"""zlib level of the figure's PNG (1: fastest; the figure is mostly flat colour) [-]."""

LAW_TITLES = {LawName.PBC_LSE: "PBC-LSE (29)", LawName.PBC: "PBC (28)", LawName.EGC: "EGC (52)",
              LawName.PID: "PID (53)"}
"""Legend names of the laws, with the paper's equation numbers."""


class PanelFigure:
    """Step response and torque of one or two laws on an ``n``-joint robot.

    Parameters
    ----------
    n : int
        Number of joints.
    laws : sequence of LawName
        The tuned law first, then (optionally) the comparison law, drawn dashed.
    figsize : (float, float)
        Figure size [in].
    dpi : float
        Resolution of the PNG [dots per inch].
    """

    def __init__(self, n: int, laws: Sequence[LawName], figsize: tuple[float, float] = (8.0, 5.6),
                 dpi: float = 80.0) -> None:
        self.n = n
        self.laws = tuple(laws)
        self.figure = Figure(figsize=figsize, dpi=dpi)  # fixed margins: no layout engine to run on every draw
        self.figure.subplots_adjust(left=0.1, right=0.98, top=0.94, bottom=0.09, hspace=0.08)
        self.canvas = FigureCanvasAgg(self.figure)
        self.ax_q, self.ax_tau = self.figure.subplots(2, 1, sharex=True)
        self.q_lines: dict[tuple[LawName, int], Line2D] = {}
        self.tau_lines: dict[tuple[LawName, int], Line2D] = {}
        self.qd_lines: dict[int, Line2D] = {}
        for k, law in enumerate(self.laws):
            style = {"ls": "-" if k == 0 else "--", "lw": 1.2 if k == 0 else 0.9, "alpha": 1.0 if k == 0 else 0.6}
            for i in range(n):
                colour = f"C{i}"
                self.q_lines[law, i], = self.ax_q.plot([], [], color=colour, **style)
                self.tau_lines[law, i], = self.ax_tau.plot([], [], color=colour, drawstyle="steps-post", **style)
        for i in range(n):
            self.qd_lines[i] = self.ax_q.axhline(0.0, color=f"C{i}", ls=":", lw=0.8)
        self.ax_q.set_ylabel("link position q [rad]")
        self.ax_tau.set_ylabel("motor torque tau_m [Nm]")
        self.ax_tau.set_xlabel("t [s]")
        for ax in (self.ax_q, self.ax_tau):
            ax.grid(alpha=0.3)
        # one legend, joints by colour and laws by line style (a legend per axes costs a render each)
        handles = [Line2D([], [], color=f"C{i}", lw=1.2) for i in range(n)]
        handles += [Line2D([], [], color="k", ls="-" if k == 0 else "--", lw=1.0) for k in range(len(self.laws))]
        self.ax_q.legend(handles, [f"joint {i + 1}" for i in range(n)] + [LAW_TITLES[law] for law in self.laws],
                         loc="lower right", fontsize="small", ncols=len(handles), handlelength=1.5,
                         columnspacing=1.0)
        self.title = self.ax_q.set_title("")
        self._axes_layer: object = None
        self._stale: set[Axes] = set()
        self._background: object = None
        self._shown: dict[LawName, SimResult] = {}
        self._qd: tuple[float, ...] = ()

    def show(self, results: Mapping[LawName, SimResult], title: str = "") -> None:
        """Put the runs' q and tau into the lines (the full record, every tick).

        The y-limits change only when the data leave them or fill less than
        :data:`MIN_FILL` of them (then the next :meth:`draw` renders the axes layer again).
        """
        for law, res in results.items():
            if law is not self.laws[0] and self._shown.get(law) is res:
                continue  # the comparison run did not change: its lines stay in the background
            self._shown[law] = res
            if law is not self.laws[0]:
                self._background = None
            for i in range(self.n):
                self.q_lines[law, i].set_data(res.t, res.q[i])
                self.tau_lines[law, i].set_data(res.t, res.tau[i])
        first = results[self.laws[0]]
        qd = tuple(float(v) for v in first.qd)
        if qd != self._qd:
            self._qd = qd
            for i in range(self.n):
                self.qd_lines[i].set_ydata([qd[i], qd[i]])
            self._background = None
        t_end = float(first.t[-1])
        if self.ax_q.get_xlim() != (0.0, t_end):
            self.ax_q.set_xlim(0.0, t_end)
            self._axes_layer = None
        q_data = [*(r.q for r in results.values()), first.qd[:, None]]
        for ax, data in ((self.ax_q, q_data), (self.ax_tau, [r.tau for r in results.values()])):
            limits = _limits(ax.get_ylim(), data)
            if limits is not None:
                ax.set_ylim(*limits)
                self._stale.add(ax)
        if title != self.title.get_text():
            self.title.set_text(title)
            self._background = None

    def _dynamic(self) -> list[Line2D]:
        """The tuned law's lines: redrawn on every change (everything else is in the background)."""
        return [line for (law, _), line in (*self.q_lines.items(), *self.tau_lines.items()) if law is self.laws[0]]

    def _overlay(self) -> list[Artist]:
        """The comparison law's lines, q_d and the title: drawn onto the axes layer when they change."""
        others = [line for (law, _), line in (*self.q_lines.items(), *self.tau_lines.items())
                  if law is not self.laws[0]]
        return [*others, *self.qd_lines.values(), self.title]

    def _axes_of(self, artist: Artist) -> Axes:
        return cast(Axes, self.ax_q if artist.axes is self.ax_q else self.ax_tau)

    def draw(self) -> None:
        """Render the Agg canvas in three layers (matplotlib's blitting), each cached until it changes:

        1. the axes, ticks, labels and legend (a full ``canvas.draw()`` the first time; later only
           the band of the figure holding an axes whose limits changed),
        2. the comparison law's lines, q_d and the title (when the set point, a switch or the title change),
        3. the tuned law's lines (every event).
        """
        canvas = self.canvas
        lines, overlay = self._dynamic(), self._overlay()
        if self._axes_layer is None or self._stale:
            for artist in (*lines, *overlay):
                artist.set_animated(True)
            if self._axes_layer is None:
                canvas.draw()
            else:
                canvas.restore_region(self._axes_layer)
                renderer = canvas.get_renderer()
                for ax in self._stale:
                    self._band(ax).draw(renderer)
                    ax.draw(renderer)
            self._axes_layer = canvas.copy_from_bbox(self.figure.bbox)
            for artist in (*lines, *overlay):
                artist.set_animated(False)
            self._stale.clear()
            self._background = None
        if self._background is None:
            canvas.restore_region(self._axes_layer)
            for artist in overlay:
                self._axes_of(artist).draw_artist(artist)
            self._background = canvas.copy_from_bbox(self.figure.bbox)
        canvas.restore_region(self._background)
        for line in lines:
            self._axes_of(line).draw_artist(line)

    def _band(self, ax: Axes) -> Rectangle:
        """A blank of the figure's width over ``ax`` with its tick labels (up to the middle of the gap)."""
        gap = 0.5 * (self.ax_tau.get_position().y1 + self.ax_q.get_position().y0)
        y0, y1 = (gap, 1.0) if ax is self.ax_q else (0.0, gap)
        band = Rectangle((0.0, y0), 1.0, y1 - y0, transform=self.figure.transFigure,
                         facecolor=self.figure.get_facecolor(), edgecolor="none")
        band.set_figure(self.figure)
        return band

    def png(self) -> bytes:
        """:meth:`draw` and encode the canvas as PNG (what the browser receives)."""
        self.draw()
        return encode_png(np.asarray(self.canvas.buffer_rgba()))


def encode_png(rgba: np.ndarray) -> bytes:
    """A lossless RGB PNG of an (h, w, 4) uint8 image: no row filter, zlib level :data:`PNG_COMPRESSION`.

    About half the time of Pillow's encoder at its fastest level on this figure (Pillow
    tries a filter per row), and no larger: the figure is mostly flat colour.
    """
    h, w, _ = rgba.shape
    rows = np.empty((h, 1 + 3 * w), dtype=np.uint8)
    rows[:, 0] = 0  # filter type 0 (None) for every scanline
    rows[:, 1:] = rgba[..., :3].reshape(h, 3 * w)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)  # 8-bit RGB, deflate, no filter, no interlace
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(rows.tobytes(), PNG_COMPRESSION)) + chunk(b"IEND", b""))


def _limits(current: tuple[float, float], data: Sequence[np.ndarray]) -> tuple[float, float] | None:
    """New y-limits (:data:`HEADROOM` margins) if the finite ``data`` leave ``current`` or fill less than
    MIN_FILL of it."""
    finite = [d[np.isfinite(d)] for d in data]
    finite = [d for d in finite if d.size]
    if not finite:
        return None
    lo, hi = min(float(d.min()) for d in finite), max(float(d.max()) for d in finite)
    span = max(hi - lo, 1e-3 * max(1.0, abs(hi), abs(lo)))
    c_lo, c_hi = current
    if lo >= c_lo and hi <= c_hi and span >= MIN_FILL * (c_hi - c_lo):
        return None
    return lo - HEADROOM * span, hi + HEADROOM * span


def _num(v: float, fmt: str) -> str:
    if math.isnan(v):
        return "NaN"
    return "never" if math.isinf(v) else format(v, fmt)


def indexes_html(metrics: Mapping[LawName, RunMetrics]) -> str:
    """The paper's indexes per joint and law, the effort and the saturation share, as an HTML table."""
    head = ("<tr><th>law</th><th>joint</th><th>Amp [mrad]</th><th>e_ss [mrad]</th><th>t_s [s]</th>"
            "<th>overshoot [%]</th><th>peak |tau| [Nm]</th><th>effort [Nm&sup2;s]</th><th>saturated [%]</th></tr>")
    rows = []
    for law, m in metrics.items():
        for i, j in enumerate(m.joints):
            extra = (f"<td rowspan='{len(m.joints)}'>{_num(m.effort, '.4g')}</td>"
                     f"<td rowspan='{len(m.joints)}'>{_num(100 * m.saturated_fraction, '.2f')}</td>") if i == 0 else ""
            name = f"<td rowspan='{len(m.joints)}'>{LAW_TITLES[law]}</td>" if i == 0 else ""
            rows.append(f"<tr>{name}<td>{i + 1}</td><td>{_num(1e3 * j.amp, '.3f')}</td>"
                        f"<td>{_num(1e3 * j.e_ss, '.3f')}</td><td>{_num(j.t_s, '.3f')}</td>"
                        f"<td>{_num(j.overshoot_pct, '.2f')}</td><td>{_num(j.peak_torque, '.2f')}</td>{extra}</tr>")
    return f"<table class='fjr-indexes'>{head}{''.join(rows)}</table>"


def modes_html(modes: Mapping[LawName, Sequence[Mode] | None], count: int) -> str:
    """The ``count`` slowest modes of each law's linearised loop as an HTML table (``None``: no equilibrium)."""
    head = ("<tr><th>law</th><th>#</th><th>frequency [Hz]</th><th>damping [-]</th><th>decay rate [1/s]</th>"
            "<th>lives in</th></tr>")
    rows = []
    for law, ms in modes.items():
        if ms is None:
            rows.append(f"<tr><td>{LAW_TITLES[law]}</td><td colspan='5'>no unsaturated equilibrium found: "
                        "no linear modes</td></tr>")
            continue
        for k, md in enumerate(ms[:count], start=1):
            name = f"<td rowspan='{min(count, len(ms))}'>{LAW_TITLES[law]}</td>" if k == 1 else ""
            part = ", ".join(f"{g} {v:.2f}" for g, v in sorted(md.participation, key=lambda kv: -kv[1]) if v >= 0.05)
            rows.append(f"<tr>{name}<td>{k}</td><td>{md.frequency:.3f}</td><td>{md.damping:.3f}</td>"
                        f"<td>{md.decay_rate:.4g}</td><td>{part}</td></tr>")
    return f"<table class='fjr-modes'>{head}{''.join(rows)}</table>"


def finite_run(result: SimResult) -> bool:
    """Whether the run stayed finite (a diverged loop has NaN indexes)."""
    return bool(np.isfinite(result.q).all() and np.isfinite(result.tau).all())
