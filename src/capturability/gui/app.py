"""The capture-region explorer page (Panel + Bokeh), one :class:`ExplorerApp` per browser session.

Everything the paper's Matlab GUI (Multimedia Extension 1) did: the four models, a
real-time animated simulation with start / pause / reset and speed, clicking the next
step, setting the CoP (Shift-, Ctrl- or Alt-click in the foot), the single lunge, the
options "optimal CoP placement", "optimal foot orientation" and "automatic capture", and
the live N-step capture regions (N = 1 … 4, ∞) with the ICP, CoP, CMP and CoM. Beyond it:
parameters in physical units with presets, dragging the CoM and its velocity arrow,
pushes, a panel of d_N and margins, stepping stones, PNG/SVG/JSON export, loading a state
and a shareable URL.
"""

from __future__ import annotations

import collections
import contextlib
import ctypes
import ctypes.util
import gc
import html
import io
import json
import logging
import math
import os
import time
import weakref
from typing import Any, cast
from urllib.parse import urlencode

import numpy as np
import panel as pn
from bokeh.events import DoubleTap, Tap
from bokeh.models import ColumnDataSource, CustomJS, HoverTool, InlineStyleSheet, PointDrawTool, Range1d
from bokeh.models.annotations import Arrow as _Arrow
from bokeh.models.annotations.arrows import NormalHead
from bokeh.models.widgets.markups import Div
from bokeh.plotting import figure
from panel.io.state import set_curdoc

from ..errors import CapturabilityError, InvalidParameterError, LungeConstraintError
from .engine import MAX_JSON_CHARS, MODEL_LABELS, PRESETS, TRAIL_MAX, Explorer, Parameters, flags_of_kind, kind_from_flags, parse_json, short
from .export import REGION_COLORS, icp_line, render_view
from .regions_layer import N_VALUES, MoreSteps, n_label

__all__ = ["ExplorerApp", "create_app"]

# Bokeh's type stubs are stricter than its runtime (renderer lists, padding); these are untyped aliases
Arrow: Any = _Arrow

LOG = logging.getLogger("capturability.gui")
FRAME_PERIOD_MS = 25  # animation period (40 frames per second requested)
MAX_FRAME_DT_S = 1.0  # a longer gap between frames (a stalled server) is not replayed in one jump
PANE_PERIOD_S = 0.25  # while animating, the text panels are refreshed 4 times a second (the plot every frame)
PLOT_SIZE = 520  # plot frame (px); the page fits 1280 x 800 (sidebar, plot, panels; the parameter column wraps below)
HELP = "Click: the next step (inside the dashed step circle). Right- or Shift-click in the foot: the CoP."
#: Longest message shown (characters); longer ones are cut with "…" (they quote at most 40 characters of input).
MAX_MESSAGE_CHARS = 400
#: Largest file accepted by "load state" / "load stones" (bytes).
MAX_FILE_BYTES = MAX_JSON_CHARS
#: Frames are skipped while more than this many bytes wait to be sent to the session's browser.
MAX_BACKLOG_BYTES = 64_000
#: Animation frames sent but not yet drawn by the page (acknowledged) at most; further frames are dropped
#: (the next one shown advances by the time elapsed).
MAX_IN_FLIGHT = 2
#: A page that acknowledges nothing for this long (s) gets the next frame anyway.
ACK_TIMEOUT_S = 1.0
#: ``CAPTURABILITY_GUI_TIMING=1``: every redraw message carries the server's timestamps (epoch ms: input handled,
#: redraw started, message built), which the page keeps in ``window.__cap_timing`` with its own (bench/gui.py).
TIMING = os.environ.get("CAPTURABILITY_GUI_TIMING", "") == "1"
def _legend_html() -> str:
    """The plot's legend as static HTML beside the canvas.

    (A Bokeh legend on the canvas is re-laid out at every data change; with the live
    animation that cost the browser ~8 ms per frame.)
    """

    def box(fill: str, line: str = "#08306b", style: str = "solid") -> str:
        return (f'<span style="display:inline-block;width:16px;height:11px;background:{fill};border:1px {style} {line};'
                f'vertical-align:middle;margin-right:6px"></span>')

    def line(color: str, style: str = "solid", width: int = 2) -> str:
        return (f'<span style="display:inline-block;width:18px;height:0;border-top:{width}px {style} {color};'
                f'vertical-align:middle;margin-right:4px"></span>')

    def sym(ch: str, color: str) -> str:
        return f'<span style="display:inline-block;width:18px;color:{color};font-weight:bold;text-align:center;margin-right:4px">{ch}</span>'

    rows = [box(REGION_COLORS[n]) + f"{n_label(n)}-step capture region" for n in N_VALUES]
    rows += [box("#d9c8a9", "#8c6d46") + "stepping stone", box("#bdbdbd", "#636363") + "earlier footprint",
             box("rgba(255,255,255,0.4)", "black") + "stance foot", line("#444444", "dashed", 1) + "step circle (l_max)",
             line("#7a0177") + "CoM trajectory", line("#e6550d", "dotted") + "ICP line",
             sym("●", "black") + "CoM (drag it)", sym("→", "black") + "velocity/ω₀ (drag the tip)",
             sym("✕", "#e6550d") + "ICP", sym("■", "#31a354") + "CoP", sym("▲", "#de2d26") + "CMP", sym("⊕", "#d95f0e") + "next step"]
    return '<div id="legend" style="font-size:12px;line-height:19px">' + "<br>".join(rows) + "</div>"


#: Browser side of the right click: data coordinates of a ``contextmenu`` event on the plot go to a source.
RIGHT_CLICK_JS = """
const attach = () => {
  const view = Bokeh.index.find_one(plot);
  if (view == null) { setTimeout(attach, 100); return; }
  const el = view.canvas_view.el;
  if (view.el.__cap_right_click) return;
  view.el.__cap_right_click = true;
  // capture phase on the whole plot: neither the browser's nor Bokeh's menu opens, and the gesture
  // recogniser never sees a right button press (which swallowed the next left click)
  const inside = (ev) => {
    const r = el.getBoundingClientRect();
    const sx = ev.clientX - r.left, sy = ev.clientY - r.top;
    const b = view.frame.bbox;
    return (sx >= b.left && sx <= b.right && sy >= b.top && sy <= b.bottom) ? [sx, sy] : null;
  };
  const host = view.el;
  for (const kind of ["pointerdown", "pointerup", "mousedown", "mouseup"]) {
    host.addEventListener(kind, (ev) => { if (ev.button === 2) { ev.stopImmediatePropagation(); ev.stopPropagation(); } }, true);
  }
  host.addEventListener("contextmenu", (ev) => {
    ev.preventDefault(); ev.stopImmediatePropagation(); ev.stopPropagation();
    const q = inside(ev);
    if (q == null) return;
    const n = (src.data.n.length ? src.data.n[0] : 0) + 1;
    src.data = {x: [view.frame.x_scale.invert(q[0])], y: [view.frame.y_scale.invert(q[1])], n: [n]};
  }, true);
};
attach();
"""
#: Browser side of a redraw: one message (the ``frame`` source's JSON text) carries every changed source and
#: panel text; it is applied here in one go, locally (``sync: false``: nothing is sent back to the server).
#: JSON text (parsed, never evaluated) and plain numbers; the panel texts are the server's own markup, with
#: any user-supplied text in them escaped (see ``_info_html``).
FRAME_JS = """
const t_recv = performance.now();
const col = (frame.data instanceof Map) ? frame.data.get("json") : frame.data.json;
const text = (col != null && col.length) ? col[0] : "";
if (!text) return;
const msg = JSON.parse(text);
const src = msg.src || {}, tx = msg.text || {};
for (const name of Object.keys(src)) { const m = sources[name]; if (m != null) m.setv({data: src[name]}, {sync: false}); }
for (const name of Object.keys(tx)) {
  // a panel text: its markup replaced in place. A change of the Div's text would make BokehJS re-render the
  // Div and lay the page out again (the plot's canvas too); the model keeps the text (silently) for any later render
  const m = texts[name]; if (m == null) continue;
  const v = Bokeh.index.find_one(m);
  if (v != null && v.markup_el != null && !m.render_as_text) { m.setv({text: tx[name]}, {silent: true}); v.markup_el.innerHTML = tx[name]; }
  else m.setv({text: tx[name]}, {sync: false});
}
const st = msg.stream || {};
for (const name of Object.keys(st)) {
  const m = sources[name]; if (m != null) m.stream_to(m.properties.data, st[name], msg.rollover, {sync: false});
}
if (msg.seq != null) {  // an animation frame: acknowledged when drawn (the server sends the next ones only then)
  requestAnimationFrame(() => { ack.data = {seq: [msg.seq]}; });
}
if (msg.ts) {  // timing mode only (CAPTURABILITY_GUI_TIMING=1): the page's receive and apply times next to the server's
  const rec = {ts: msg.ts, seq: msg.tseq, recv: performance.timeOrigin + t_recv, applied: performance.timeOrigin + performance.now()};
  (window.__cap_timing = window.__cap_timing || []).push(rec);
}
"""
#: Chord tolerance of the drawn regions, in screen pixels of the current view (rounded down to a power of 2 in m).
CHORD_TOL_PX = 0.3
KEY = {1: "1", 2: "2", 3: "3", 4: "4", math.inf: "inf"}
STYLE = """
table {border-collapse: collapse; font-size: 13px;}
td, th {padding: 2px 8px; border-bottom: 1px solid #ddd; text-align: right;}
th {background: #f3f3f3;}
"""


class _FrameBudget:
    """Shares the server process's time among the sessions that animate at once.

    All sessions run in one process; each frame costs a few milliseconds (computing,
    serialising, sending). With many sessions animating, frames that would take more
    than :attr:`share` of the process's time are skipped, so that interactions stay fast
    and every animation keeps real time (a frame advances by the time elapsed).
    """

    share = 0.4  # of the process time, as measured by the frames themselves (serialisation comes on top)

    def __init__(self) -> None:
        self.running: weakref.WeakSet[Any] = weakref.WeakSet()
        self.cost = 0.008  # s per frame, running average

    def interval(self) -> float:
        """Shortest time between two frames of one session (s)."""
        n = len(self.running)
        period = FRAME_PERIOD_MS / 1000.0
        return period if n <= 1 else max(period, n * self.cost / self.share)  # one session always gets every frame

    def record(self, seconds: float) -> None:
        self.cost = 0.9 * self.cost + 0.1 * seconds


BUDGET = _FrameBudget()


class _Checkbox(pn.widgets.Checkbox):
    """A checkbox whose changes reach the server at once (Panel debounces widget changes by 50 ms)."""

    _debounce = 0


class _FloatInput(pn.widgets.FloatInput):
    """A number field whose value reaches the server at once.

    Panel debounces widget changes by 50 ms; a value typed and then applied at once
    (Enter, then the Apply button) could otherwise be read before it arrived.
    """

    _debounce = 0


class _RadioButtonGroup(pn.widgets.RadioButtonGroup):
    """A button group whose choice reaches the server at once: a plot click right after switching the click mode
    must find the new mode (Panel debounces widget changes by 50 ms)."""

    _debounce = 0


class _Text:
    """A Bokeh ``Div`` whose text is set directly: one cheap property change per update.

    (Updating a Panel HTML pane can make Panel resend its stylesheets, which costs the
    browser tens of milliseconds each time.)
    """

    def __init__(self, text: str, width: int, height: int | None = None, css: str = "") -> None:
        sheets: list[Any] = [InlineStyleSheet(css=css)] if css else []
        self.div = Div(text=text, width=width, height=height, margin=(0, 10, 0, 10), stylesheets=sheets)
        self.panel = pn.pane.Bokeh(self.div)

    @property
    def object(self) -> str:
        return str(self.div.text)

    @object.setter
    def object(self, text: str) -> None:
        if self.div.text != text:
            self.div.text = text


_MESSAGE_COLORS = {"danger": ("#f8d7da", "#58151c", "#f1aeb5"), "warning": ("#fff3cd", "#664d03", "#ffe69c"),
                   "info": ("#cff4fc", "#055160", "#9eeaf9")}


def cut(text: str, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``text`` cut to ``limit`` characters with "…"."""
    return text if len(text) <= limit else text[: limit - 1] + "…"


class _Message:
    """The one way any text that may hold user input (errors, hints) reaches the page.

    A Bokeh ``Div`` with ``render_as_text=True``: BokehJS sets it as the element's text,
    never parses it as markup, so nothing a URL, a file or a field holds can become HTML.
    Messages are cut to :data:`MAX_MESSAGE_CHARS` and wrap inside the box.
    """

    def __init__(self, width: int, css_class: str, hide_empty: bool) -> None:
        self.hide_empty = hide_empty
        self.div = Div(text="", render_as_text=True, width=width, margin=(2, 10, 2, 10), css_classes=[css_class],
                       visible=not hide_empty, styles=self._styles("info"), name=css_class)
        self.panel = pn.pane.Bokeh(self.div)
        self.kind = "info"

    @staticmethod
    def _styles(kind: str) -> dict[str, str | None]:
        bg, fg, border = _MESSAGE_COLORS[kind]
        return {"background": bg, "color": fg, "border": f"1px solid {border}", "border-radius": "5px", "padding": "6px 10px",
                "font-size": "13px", "white-space": "pre-wrap", "overflow-wrap": "anywhere", "box-sizing": "border-box",
                "max-height": "7.5em", "overflow-y": "auto"}

    @property
    def text(self) -> str:
        return str(self.div.text)

    def set(self, text: str, kind: str = "info") -> None:
        text = cut(str(text))
        if kind != self.kind:
            self.kind = kind
            self.div.styles = self._styles(kind)
        vis = bool(text) or not self.hide_empty
        # shown before the new text arrives, hidden after it: BokehJS does not re-render a hidden Div's text
        if vis and not self.div.visible:
            self.div.visible = True
        if self.div.text != text:
            self.div.text = text
        if not vis and self.div.visible:
            self.div.visible = False


def _fmt(x: float, nd: int = 4) -> str:
    """A number for the panels: fixed decimals, scientific beyond 1e6, "n/a" when not finite."""
    x = float(x)
    if not math.isfinite(x):
        return "n/a"
    return f"{x:.{nd}f}" if abs(x) < 1e6 else f"{x:.{nd}g}"


def _finite(x: Any) -> Any:
    """``x`` (nested lists and dicts of numbers) with every non-finite float replaced by ``None``."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def _steps_text(steps: Any) -> str:
    if isinstance(steps, MoreSteps):
        return str(steps)
    if steps is None:
        return "not capturable"
    if steps == math.inf:
        return "∞"
    if isinstance(steps, (int, np.integer)) and 0 <= int(steps) <= 10**6:
        return str(int(steps))
    return "—"


_LIBC: Any = None


def release_memory() -> None:
    """Collect garbage and hand freed heap pages back to the system (glibc ``malloc_trim``)."""
    global _LIBC
    gc.collect()
    if _LIBC is None:
        name = ctypes.util.find_library("c")
        try:
            _LIBC = ctypes.CDLL(name) if name else False
        except OSError:
            _LIBC = False
    if _LIBC and hasattr(_LIBC, "malloc_trim"):
        _LIBC.malloc_trim(0)


class ExplorerApp:
    """The widgets, the plot and the callbacks of one session.

    Parameters
    ----------
    query : mapping, optional
        The page's URL query (``pn.state.session_args``); holds the model, the parameters,
        the state and the footholds (see :meth:`Explorer.from_query`). A malformed query is
        reported in the page and the defaults are used.
    """

    def __init__(self, query: dict[str, Any] | None = None) -> None:
        self.error_text = ""
        try:
            self.ex = Explorer.from_query(query or {})
        except Exception as exc:  # whatever the URL holds, the page opens and says what was wrong
            self.ex = Explorer()
            self.error_text = f"Could not use the URL: {self._explain(exc)}. Showing the default view instead."
        self.running = False
        self.doc: Any = pn.state.curdoc if (pn.state.curdoc is not None and pn.state.curdoc.session_context is not None) else None
        self._pending: dict[str, bool] | None = None  # a redraw waiting for the next tick (coalesced)
        self._error_again: str | None = None  # an error message to send again once Panel releases the document
        self._t_req = self._t_flush = 0.0  # epoch s: the first input of the pending redraw, its start (timing mode)
        self._in_flight: collections.deque[tuple[int, float]] = collections.deque()  # animation frames not drawn yet
        self.redraws = 0
        self.skipped_frames = 0
        self._last_tick = 0.0
        self._cb: Any = None
        self._syncing = False
        self._sent: dict[str, Any] = {}
        self._last_panes = 0.0
        self._draft: list[tuple[float, float]] = []  # vertices of a stepping stone being drawn (m)
        self.frames = 0
        self.frames_sent = 0
        self._live = False  # the page is shown: changes go out as one message (before: set on the models directly)
        self._trail_obj: Any = None  # the trail list last sent, its length and last point (see _trail_update)
        self._trail_len = 0
        self._trail_last: Any = None
        self._build_plot()
        self._build_widgets()
        self._draw(update_url=False, panes=True)
        self._live = self.doc is not None
        self.w_share.value = "?" + urlencode(self.ex.to_query())

    # ------------------------------------------------------------------ plot
    def _build_plot(self) -> None:
        ex = self.ex
        span = 1.6 * ex.model.l_max + ex.model.z0 * 0.2
        cx, cy = float(ex.sim.ankle[0]), float(ex.sim.ankle[1])
        self.x_range = Range1d(start=cx - span, end=cx + span, name="x_range")
        self.y_range = Range1d(start=cy - span, end=cy + span, name="y_range")
        p = figure(
            frame_width=PLOT_SIZE,
            frame_height=PLOT_SIZE,
            x_range=self.x_range,
            y_range=self.y_range,
            tools="pan,wheel_zoom,reset",
            toolbar_location="above",
            title="N-step capture regions",  # static: a changing title re-lays out the plot in the browser
            x_axis_label="x (m)",
            y_axis_label="y (m)",
            name="plot",
        )
        cast(Any, p.title).text_font_size = "14px"
        self.src: dict[str, ColumnDataSource] = {}

        def src(name: str, **cols: Any) -> ColumnDataSource:
            s = ColumnDataSource(data=cols, name=name)
            self.src[name] = s
            return s

        p.patches("xs", "ys", source=src("footholds", xs=[], ys=[]), fill_color="#d9c8a9", line_color="#8c6d46", fill_alpha=0.9)
        p.line("x", "y", source=src("stone_draft", x=[], y=[]), line_color="#8c6d46", line_dash="dashed", line_width=2)
        # the planned step sequence on the stones (plan_capture): footholds joined in order, numbered
        p.line("x", "y", source=src("plan", x=[], y=[], label=[]), line_color="#3f007d", line_dash="dashdot", line_width=1.5,
               level="overlay")
        p.scatter("x", "y", source=self.src["plan"], marker="circle", size=9, fill_color="#ffffff", line_color="#3f007d",
                  line_width=2, level="overlay")
        p.text("x", "y", text="label", source=self.src["plan"], x_offset=6, y_offset=-4, text_font_size="11px",
               text_color="#3f007d", level="overlay")
        p.scatter("x", "y", source=self.src["stone_draft"], marker="square", size=7, color="#8c6d46")
        for n in reversed(N_VALUES):
            col = REGION_COLORS[n]
            p.multi_polygons(
                "xs", "ys", source=src(f"region_{KEY[n]}", xs=[], ys=[]), fill_color=col, fill_alpha=0.85, line_color="#08306b", line_width=0.6
            )
            p.multi_line("xs", "ys", source=src(f"region_line_{KEY[n]}", xs=[], ys=[]), line_color=col, line_width=5)
        p.patches("xs", "ys", source=src("footprints", xs=[], ys=[]), fill_color="#bdbdbd", line_color="#636363", fill_alpha=0.6)
        p.scatter("x", "y", source=src("footprint_points", x=[], y=[]), size=6, color="#636363")
        p.patch("x", "y", source=src("foot", x=[], y=[]), fill_color="#ffffff", fill_alpha=0.35, line_color="black", line_width=2)
        p.circle(
            "x", "y", radius="r", source=src("step_circle", x=[], y=[], r=[]), fill_alpha=0, line_dash="dashed", line_color="#444444", line_width=1.2
        )
        p.line("x", "y", source=src("trail", x=[], y=[]), line_color="#7a0177", line_width=1.5)
        p.line("x", "y", source=src("icp_line", x=[], y=[]), line_color="#e6550d", line_dash="dotted", line_width=1.5)
        self.arrow = Arrow(
            end=NormalHead(size=10, fill_color="black"),
            line_width=2,
            source=src("velocity", x0=[], y0=[], x1=[], y1=[]),
            x_start="x0",
            y_start="y0",
            x_end="x1",
            y_end="y1",
        )
        p.add_layout(self.arrow)
        p.scatter(
            "x", "y", source=src("pending", x=[], y=[]), marker="circle_cross", size=16, fill_alpha=0, line_color="#d95f0e", line_width=2
        )
        cop = p.scatter("x", "y", source=src("cop", x=[], y=[]), marker="square", size=10, color="#31a354")
        cmp = p.scatter("x", "y", source=src("cmp", x=[], y=[]), marker="triangle", size=11, color="#de2d26")
        icp = p.scatter("x", "y", source=src("icp", x=[], y=[]), marker="x", size=14, line_width=3, color="#e6550d")
        com = p.scatter("x", "y", source=src("com", x=[], y=[]), marker="circle", size=13, color="black")
        # drag handles: the CoM and the tip of the velocity arrow (CoM + velocity/omega0 = the ICP)
        self.handles = src("handles", x=[], y=[])
        hr: Any = p.scatter("x", "y", source=self.handles, size=18, fill_alpha=0.0, line_color="#555555", line_dash="dotted")
        self.drag_tool = PointDrawTool(renderers=[hr], add=False, drag=True, description="Drag the CoM and its velocity arrow")
        markers: list[Any] = [com, icp, cop, cmp]
        p.add_tools(self.drag_tool, HoverTool(renderers=markers, tooltips=[("", "$name"), ("(x, y)", "(@x{0.000}, @y{0.000}) m")]))
        for rr, nm in zip(markers, ("CoM", "ICP", "CoP", "CMP"), strict=True):
            rr.name = nm
        p.toolbar.active_drag = self.drag_tool  # dragging the CoM / arrow tip is the default gesture; pan is in the toolbar
        p.context_menu = None  # right click sets the CoP; Bokeh's tool menu there would switch tools (and swallow a click)
        self.handles.on_change("data", self._guard3(self._on_drag))
        p.on_event(Tap, self._guard(self._on_tap))
        # BokehJS turns a second tap within 300 ms (anywhere) into a double tap: treat it as a tap too
        p.on_event(DoubleTap, self._guard(self._on_tap))
        # right click: the browser reports it to a small source that the server watches (Bokeh has no Python event for it)
        self.right_click = ColumnDataSource(data={"x": [], "y": [], "n": []}, name="right_click")
        p.scatter("x", "y", source=self.right_click, size=0, alpha=0.0)  # puts the source in the document (synced)
        self.right_click_js = CustomJS(args={"plot": p, "src": self.right_click}, code=RIGHT_CLICK_JS)
        self.right_click.on_change("data", self._guard3(self._on_right_click))
        p.x_range.on_change("end", self._guard3(self._on_range))
        # the redraw message: its JSON text holds the changed sources and texts (see FRAME_JS); it reaches
        # the document through the plot's tags
        self.frame = ColumnDataSource(data={"json": [""], "seq": [0]}, name="frame")
        # the page acknowledges each animation frame once it has drawn it (FRAME_JS): frames are not sent faster
        # than the page shows them (see _tick)
        self.ack = ColumnDataSource(data={"seq": [0]}, name="ack")
        self.ack.on_change("data", self._guard3(self._on_ack))
        p.tags = [self.frame, self.ack]
        self.plot = p

    # ------------------------------------------------------------------ widgets
    def _build_widgets(self) -> None:
        ex = self.ex
        foot, rm = flags_of_kind(ex.kind)
        self.w_foot = _Checkbox(css_classes=["cap-foot"], name="enable foot", value=foot)
        self.w_rm = _Checkbox(css_classes=["cap-rm"], name="enable reaction mass", value=rm)
        self.w_model_label = _Text(self._model_html(), width=290)
        self.w_foot.param.watch(self._guard(self._on_model), "value")
        self.w_rm.param.watch(self._guard(self._on_model), "value")

        self.w_start = pn.widgets.Toggle(css_classes=["cap-start"], name="▶ Start", value=False, button_type="success", width=100)
        self.w_start.param.watch(self._guard(self._on_start), "value")
        self.w_reset = pn.widgets.Button(css_classes=["cap-reset"], name="⟲ Reset", button_type="default", width=100)
        self.w_reset.on_click(lambda e: self._do(self.ex.reset))
        self.w_speed = pn.widgets.FloatSlider(
            css_classes=["cap-speed"], name="speed (× real time)", start=0.05, end=2.0, step=0.05,
            value=min(max(float(ex.options.speed), 0.05), 2.0), width=260
        )
        self.w_speed.param.watch(self._guard(lambda e: self._set_option("speed", float(e.new))), "value")
        self.w_clock = _Text("", width=270, height=22)

        self.w_mode = _RadioButtonGroup(
            css_classes=["cap-mode"],
            name="click sets",
            options=["step", "CoP", "stone", "polygon"],
            value="step",
            button_type="primary",
            button_style="outline",
            width=260,
        )
        # no start/end bounds on the number fields: the browser would silently put back the old value;
        # the server refuses a bad value with a message instead (see _checked_field)
        self.w_stone_size = _FloatInput(
            css_classes=["cap-stone-size"], name="stone size (m)", value=round(0.25 * ex.model.l_max, 4), step=0.01, width=130
        )
        self._last_valid: dict[str, float] = {"stone size": round(0.25 * ex.model.l_max, 4)}
        self.w_stone_size.param.watch(self._guard(lambda e: self._checked_field(self.w_stone_size, "stone size", "m", e.new)), "value")

        self.w_lunge = pn.widgets.Button(css_classes=["cap-lunge"], name="Lunge", button_type="warning", width=100)
        self.w_lunge.on_click(lambda e: self._do(self.ex.start_lunge))
        self.w_lunge_angle = pn.widgets.FloatSlider(
            css_classes=["cap-lunge-angle"], name="lunge angle (rad)", start=0.0, end=round(2 * math.pi, 4), step=0.01,
            value=round(float(ex.options.lunge_angle) % (2 * math.pi), 4), width=260
        )
        self.w_lunge_angle.param.watch(self._guard(lambda e: self._set_option("lunge_angle", float(e.new))), "value")
        self.w_opt_lunge = _Checkbox(css_classes=["cap-opt-lunge"], name="optimal lunge angle", value=ex.options.optimal_lunge)
        self.w_opt_lunge.param.watch(self._guard(lambda e: self._set_option("optimal_lunge", bool(e.new))), "value")

        self.w_opt_cop = _Checkbox(css_classes=["cap-opt-cop"], name="optimal CoP placement", value=ex.options.optimal_cop)
        self.w_opt_cop.param.watch(self._guard(lambda e: self._set_option("optimal_cop", bool(e.new))), "value")
        self.w_opt_yaw = _Checkbox(css_classes=["cap-opt-yaw"], name="optimal foot orientation", value=ex.options.optimal_yaw)
        self.w_opt_yaw.param.watch(self._guard(lambda e: self._set_option("optimal_yaw", bool(e.new))), "value")
        self.w_auto = _Checkbox(css_classes=["cap-auto"], name="automatic capture", value=ex.options.auto_capture)
        self.w_auto.param.watch(self._guard(lambda e: self._set_option("auto_capture", bool(e.new))), "value")

        self.w_push_dir = pn.widgets.FloatSlider(
            css_classes=["cap-push-dir"], name="push direction (rad)", start=0.0, end=round(2 * math.pi, 4), step=0.01, value=0.0, width=260
        )
        self.w_push_mag = pn.widgets.FloatInput(
            css_classes=["cap-push-mag"],
            name="push impulse (N s)",
            value=round(0.2 * ex.model.mass_value * ex.model.z0 * ex.omega0, 4),
            step=0.1,
            width=130,
        )
        self._last_valid["push impulse"] = round(0.2 * ex.model.mass_value * ex.model.z0 * ex.omega0, 4)
        self.w_push_mag.param.watch(self._guard(lambda e: self._checked_field(self.w_push_mag, "push impulse", "N s", e.new)), "value")
        self.w_push = pn.widgets.Button(css_classes=["cap-push"], name="Push", button_type="danger", width=100)
        self.w_push.on_click(lambda e: self._do(lambda: self.ex.push(float(self.w_push_dir.value or 0.0), self._last_valid["push impulse"])))

        # parameters (physical units)
        self.w_preset = pn.widgets.Select(css_classes=["cap-preset"], name="preset", options=list(PRESETS), value=ex.params.preset, width=280)
        self.w_preset.param.watch(self._guard(self._on_preset), "value")
        self.w_params: dict[str, pn.widgets.FloatInput] = {}
        labels = {
            "z0": "z0 CoM height (m)",
            "l_max": "l_max max step length (m)",
            "dt_step": "Δt_s min step time (s)",
            "g": "g gravity (m/s²)",
            "r_max": "r_max foot size (m)",
            "mass": "m mass (kg)",
            "inertia": "J inertia (kg m²)",
            "theta_max": "θ_max angle limit (rad)",
            "tau_hip_max": "τ_hip,max torque (N m)",
        }
        for k, lab in labels.items():
            self.w_params[k] = _FloatInput(
                name=lab, css_classes=[f"cap-param-{k}"], value=round(float(getattr(ex.params, k)), 6), step=0.01, width=135
            )
        self.w_long = _Checkbox(
            css_classes=["cap-long"], name="allow_long_lunge (lunge may outlast Δt_s)", value=ex.params.allow_long_lunge
        )
        self.w_apply = pn.widgets.Button(css_classes=["cap-apply"], name="Apply parameters", button_type="primary", width=160)
        self.w_apply.on_click(lambda e: self._on_apply())

        # footholds, export, load
        self.w_use_stones = _Checkbox(
            css_classes=["cap-use-stones"], name="clip regions to stepping stones", value=ex.options.use_footholds
        )
        self.w_use_stones.param.watch(self._guard(lambda e: self._set_option("use_footholds", bool(e.new))), "value")
        self.w_stones_all = _RadioButtonGroup(
            css_classes=["cap-stones-constrain"], options=["next step only", "every step"], button_type="default",
            value="every step" if ex.options.stones_every_step else "next step only", width=260)
        self.w_stones_all.param.watch(
            self._guard(lambda e: self._set_option("stones_every_step", e.new == "every step")), "value")
        self.w_clear_stones = pn.widgets.Button(css_classes=["cap-clear-stones"], name="Clear stones", width=110)
        self.w_finish_stone = pn.widgets.Button(css_classes=["cap-finish-stone"], name="Close polygon", width=130)
        self.w_finish_stone.on_click(lambda e: self._do(self._finish_stone))
        self.w_clear_stones.on_click(lambda e: self._do(self.ex.footholds.clear))
        self.w_load_stones = pn.widgets.FileInput(css_classes=["cap-load-stones"], accept=".json", name="load stones (JSON)", width=280)
        self.w_load_stones.param.watch(self._guard(self._on_load_stones), "value")
        def view_download(fmt: str) -> pn.widgets.FileDownload:
            return pn.widgets.FileDownload(css_classes=[f"cap-{fmt}"], callback=lambda: self._export(fmt),
                                           filename=f"capture_regions.{fmt}", label=fmt.upper(), button_type="light",
                                           width=85, embed=False)

        self.w_png = view_download("png")
        self.w_svg = view_download("svg")
        self.w_json = pn.widgets.FileDownload(
            css_classes=["cap-json"],
            callback=self._export_json,
            filename="capturability_state.json",
            label="state JSON",
            button_type="light",
            width=100,
            embed=False,
        )
        self.w_load = pn.widgets.FileInput(css_classes=["cap-load"], accept=".json", name="load state (JSON)", width=280)
        self.w_load.param.watch(self._guard(self._on_load_state), "value")
        self.w_share = pn.widgets.TextInput(css_classes=["cap-share"], name="share this view (URL query)", value="", width=590,
                                            disabled=False)
        # the address bar follows the view (in the browser: the server never parses the page's URL again)
        self.w_share.jscallback(value="if (cb_obj.value && cb_obj.value.startsWith('?')) "
                                      "window.history.replaceState(null, '', window.location.pathname + cb_obj.value);")

        # messages: the only path for text that may quote the user (see _Message); plain Bokeh Divs, since changing
        # a Panel pane with its own stylesheets makes Panel resend the stylesheets (~50 ms in the browser per update)
        self.w_error = _Message(590, "cap-error", hide_empty=True)
        self.w_error.set(self.error_text, "danger")
        self.w_hint = _Message(590, "cap-hint", hide_empty=False)
        self.w_hint.set(HELP, "info")
        self.w_info = _Text("", width=330, height=250, css=STYLE)
        self.w_legend = _Text(_legend_html(), width=300)

        def head(text: str) -> Any:
            return _Text(f'<div style="font-weight:bold;font-size:15px;margin:8px 0 0 0">{html.escape(text)}</div>', width=260).panel

        def note(text: str, width: int = 260) -> Any:
            return _Text(f'<div style="font-size:12px;color:#444">{html.escape(text)}</div>', width=width).panel

        sidebar = pn.Column(
            head("Model"),
            pn.Row(self.w_foot, self.w_rm),
            self.w_model_label.panel,
            head("Simulation"),
            pn.Row(self.w_start, self.w_reset),
            self.w_speed,
            self.w_clock.panel,
            note("Click in the plot sets:"),
            self.w_mode,
            note("Right-click (or Shift-, Ctrl-, Alt-click) inside the foot sets the CoP."),
            head("Lunge"),
            pn.Row(self.w_lunge, self.w_opt_lunge),
            self.w_lunge_angle,
            head("Options"),
            self.w_opt_cop,
            self.w_opt_yaw,
            self.w_auto,
            head("Push"),
            self.w_push_dir,
            pn.Row(self.w_push_mag, self.w_push),
            width=280,
            css_classes=["cap-sidebar"],
        )
        params_col = pn.Column(
            head("Parameters (physical units)"),
            self.w_preset,
            pn.GridBox(*self.w_params.values(), ncols=2),
            self.w_long,
            self.w_apply,
            head("Stepping stones"),
            self.w_use_stones,
            pn.Row(note("stones constrain:", 110), self.w_stones_all),
            pn.Row(self.w_stone_size, self.w_clear_stones),
            pn.Row(self.w_finish_stone, note("'polygon' clicks add vertices", 140)),
            self.w_load_stones,
            head("Export / load"),
            pn.Row(self.w_png, self.w_svg, self.w_json),
            self.w_load,
            width=310,
            css_classes=["cap-params"],
        )
        main = pn.Column(
            _Text('<div style="font-weight:bold;font-size:18px;margin:6px 0 0 0">Capture-region explorer (Koolen et al. 2012)</div>',
                  width=590).panel,
            self.w_error.panel,
            self.w_hint.panel,
            self.plot,
            self.w_share,
            css_classes=["cap-main"],
        )
        panels = pn.Column(self.w_info.panel, self.w_legend.panel, width=340, css_classes=["cap-panels"])
        # the columns wrap on narrow windows (1280 px: sidebar, plot and panels in a row, the parameters below)
        self.layout = pn.FlexBox(sidebar, main, panels, params_col, flex_wrap="wrap", align_items="flex-start",
                                 name="capturability explorer")
        self._text_models = {"clock": self.w_clock.div, "info": self.w_info.div}
        self.frame.js_on_change("data", CustomJS(args={"frame": self.frame, "ack": self.ack, "sources": dict(self.src), "texts": self._text_models},
                                                 code=FRAME_JS))

    # ------------------------------------------------------------------ callbacks
    def _model_html(self) -> str:
        ex = self.ex
        return f'<span id="model-name" data-kind="{ex.kind}">model: <b>{html.escape(MODEL_LABELS[ex.kind])}</b></span>'

    def _show_error(self, msg: str) -> None:
        try:
            self.w_error.set(msg, "danger")
        except RuntimeError:
            # Panel ran this widget callback as a task outside the document lock (a click that arrives while
            # the session is busy with the one before, e.g. 'Close polygon' right after a mode switch): Bokeh
            # refuses the change; set it again under the lock
            self._error_again = msg
            from tornado.ioloop import IOLoop

            IOLoop.current().add_callback(self._resend_error)

    async def _resend_error(self) -> None:
        if self._error_again is not None:
            await self._when_released(self._resend_error_now, "error message")

    def _resend_error_now(self) -> None:
        msg, self._error_again = self._error_again, None
        if msg is None:
            return
        div = self.w_error.div
        self.w_error.kind = ""  # the refused assignment may have been half made: make every property again
        div.visible = False
        div.text = ""
        self.w_error.set(msg, "danger")

    def _do(self, fn: Any) -> None:
        try:
            fn()
        except Exception as exc:  # typed errors are explained; anything else is logged and named, never shown as a traceback
            self._show_error(self._explain(exc))
            return
        self.redraw()

    def _guard(self, fn: Any) -> Any:
        """``fn`` as a widget callback that never lets an exception reach Panel (which would show a traceback)."""

        def call(event: Any) -> None:
            try:
                fn(event)
            except Exception as exc:
                self._show_error(self._explain(exc))

        return call

    def _guard3(self, fn: Any) -> Any:
        """:meth:`_guard` for Bokeh ``on_change`` callbacks ``(attr, old, new)``."""

        def call(attr: str, old: Any, new: Any) -> None:
            try:
                fn(attr, old, new)
            except Exception as exc:
                self._show_error(self._explain(exc))

        return call

    def _checked_field(self, widget: Any, name: str, unit: str, value: Any) -> None:
        """Refuse a bad number typed in a field: say so and put back the last valid value."""
        if self._syncing:
            return
        last = self._last_valid[name]
        hi = 1e3 * (self.ex.model.l_max + self.ex.model.z0) if name == "stone size" else \
            1e3 * self.ex.model.mass_value * (self.ex.model.l_max + self.ex.model.z0) * self.ex.omega0
        ok = value is not None and isinstance(value, (int, float)) and math.isfinite(float(value))
        lo_ok = ok and (float(value) > 0 if name == "stone size" else float(value) >= 0)
        if ok and lo_ok and float(value) <= hi:
            self._last_valid[name] = float(value)
            self._show_error("")
            return
        need = "> 0" if name == "stone size" else ">= 0"
        got = "nothing" if value is None else short(value, 24)
        self._syncing = True
        try:
            widget.value = last
        finally:
            self._syncing = False
        self._show_error(f"Refused: the {name} must be a number {need} and at most {hi:.4g} {unit} (got {got}); "
                         f"kept {last:.4g} {unit}.")

    def _set_option(self, name: str, value: Any) -> None:
        if self._syncing:
            return
        setattr(self.ex.options, name, value)
        if name in ("optimal_cop", "auto_capture"):
            self.ex._apply_optimal_cop()
        self.redraw()

    def _on_model(self, _event: Any) -> None:
        if self._syncing:
            return
        kind = kind_from_flags(self.w_foot.value, self.w_rm.value)
        try:
            self.ex.set_model(kind)
        except (CapturabilityError, ValueError, TypeError) as exc:
            self._show_error(self._explain(exc))
            return
        self._show_error("")
        self.w_model_label.object = self._model_html()
        self.redraw()

    def _explain(self, exc: BaseException) -> str:
        """What the user is told about an exception: its message if typed, else only its type (details go to the log)."""
        if isinstance(exc, (CapturabilityError, ValueError, TypeError)) and not isinstance(exc, (UnicodeError, RecursionError)):
            msg = cut(str(exc), MAX_MESSAGE_CHARS - 100)
        else:
            LOG.error("explorer: unexpected %s", type(exc).__name__, exc_info=exc)
            msg = f"internal error ({type(exc).__name__}); the request was not applied"
        if isinstance(exc, LungeConstraintError):
            msg = "Lunge constraint violated: " + msg + " Tick “allow_long_lunge” and apply to accept it."
        return msg

    def _on_start(self, event: Any) -> None:
        self.running = bool(event.new)
        self.w_start.name = "❚❚ Pause" if self.running else "▶ Start"
        if self.running:
            if self.ex.sim.fell:
                self.ex.reset()
            self._last_tick = time.perf_counter()
            self._in_flight.clear()
            BUDGET.running.add(self)
            if self._cb is None:
                self._cb = pn.state.add_periodic_callback(self._tick, period=FRAME_PERIOD_MS)
        else:
            BUDGET.running.discard(self)
            if self._cb is not None:
                self._cb.stop()
                self._cb = None
            self.redraw()

    def _backlog(self) -> int:
        """Bytes waiting to be sent to this session's browser (0 if unknown)."""
        try:
            ctx = self.doc.session_context
            conns = ctx._session._subscribed_connections
            return sum(len(c._socket.ws_connection.stream._write_buffer) for c in conns)
        except Exception:
            return 0

    def _on_ack(self, _attr: str, _old: Any, new: Any) -> None:
        """The page drew the animation frame ``seq``: it and every earlier frame are no longer in flight."""
        try:
            seq = int(new["seq"][0])
        except (KeyError, IndexError, TypeError, ValueError):
            return
        while self._in_flight and self._in_flight[0][0] <= seq:
            self._in_flight.popleft()

    def _behind(self, now: float) -> bool:
        """The page has not drawn the last :data:`MAX_IN_FLIGHT` animation frames yet (a slow or busy browser):
        a new frame would only queue behind them. A page that does not answer within :data:`ACK_TIMEOUT_S`
        still gets a frame now and then."""
        if len(self._in_flight) < MAX_IN_FLIGHT:
            return False
        if now - self._in_flight[-1][1] > ACK_TIMEOUT_S:
            self._in_flight.clear()
            return False
        return True

    def _tick(self) -> None:
        now = time.perf_counter()
        if now - self._last_tick < BUDGET.interval() - 0.002:
            return  # many sessions animate at once: fewer frames each, so that clicks are still served at once
        if self._pending is not None or self._behind(now) or self._backlog() > MAX_BACKLOG_BYTES:
            self.skipped_frames += 1  # the last frame is not out yet: skip this one (the next advances by the elapsed time)
            return
        self._t_req = self._t_flush = time.time()
        dt = min(now - self._last_tick, MAX_FRAME_DT_S) * float(self.ex.options.speed)
        self._last_tick = now
        try:
            self.ex.advance(dt)
        except Exception as exc:
            self._show_error(self._explain(exc))
            self.w_start.value = False
            return
        self.frames += 1
        if self.ex.sim.fell:
            self.ex.message = "The CoM fell far from the stance foot: simulation paused (Reset or Start restarts)."
            self.w_start.value = False
        now = time.perf_counter()
        panes = now - self._last_panes >= PANE_PERIOD_S or not self.running
        if panes:
            self._last_panes = now
        self._draw(update_url=False, panes=panes, anim=True)
        BUDGET.record(time.perf_counter() - now)

    def _on_tap(self, event: Any) -> None:
        mods = event.modifiers or {}
        p = (float(event.x), float(event.y))
        mode = self.w_mode.value
        if any(mods.get(k) for k in ("shift", "ctrl", "alt")) or mode == "CoP":
            self.ex.set_cop(p)
        elif mode == "polygon":
            if not self._draft or not np.allclose(self._draft[-1], p):  # a double click adds one vertex
                self._draft.append(p)
            self.ex.message = f"Stone vertex {len(self._draft)} at ({p[0]:.3f}, {p[1]:.3f}); 'Close polygon' makes the stone."
        elif mode == "stone":
            h = max(float(self.w_stone_size.value or 0.1), 1e-3) / 2
            square = [(p[0] - h, p[1] - h), (p[0] + h, p[1] - h), (p[0] + h, p[1] + h), (p[0] - h, p[1] + h)]
            if not any(np.allclose(np.mean(st, axis=0), p) for st in self.ex.footholds):  # a double click adds one stone
                self.ex.add_foothold(square)
            self.ex.message = f"Stepping stone added at ({p[0]:.3f}, {p[1]:.3f})."
        else:
            self.ex.request_step(p)
        self.redraw()

    def _finish_stone(self) -> None:
        """Turn the clicked vertices into a stepping stone (their convex hull)."""
        if len(self._draft) < 3:
            raise InvalidParameterError("footholds", f"a stepping stone needs at least 3 vertices (clicked {len(self._draft)})")
        pts, self._draft = self._draft, []
        self.ex.add_foothold(pts)
        self.ex.message = f"Stepping stone added with {len(pts)} vertices."
        self.redraw()

    def _on_right_click(self, _attr: str, _old: Any, new: Any) -> None:
        xs, ys = list(new.get("x", [])), list(new.get("y", []))
        if len(xs) == 1 and len(ys) == 1 and math.isfinite(xs[0]) and math.isfinite(ys[0]):
            self.ex.set_cop((float(xs[0]), float(ys[0])))
            self.redraw()

    def _on_drag(self, _attr: str, _old: Any, new: Any) -> None:
        if self._syncing:
            return
        self._sent.pop("handles", None)  # the browser moved them: resend whatever the state says
        xs, ys = list(new.get("x", [])), list(new.get("y", []))
        if len(xs) != 2 or len(ys) != 2:
            return
        com = np.array([xs[0], ys[0]], dtype=float)
        tip = np.array([xs[1], ys[1]], dtype=float)
        if not np.all(np.isfinite(com)) or not np.all(np.isfinite(tip)):
            return
        old_com = self.ex.sim.com
        old_icp = self.ex.icp()
        if np.allclose(com, old_com) and np.allclose(tip, old_icp):
            return
        if not np.allclose(com, old_com) and np.allclose(tip, old_icp):
            tip = tip + (com - old_com)  # dragging the CoM carries its velocity arrow along
        self.ex.set_com(com, (tip - com) * self.ex.omega0)
        self.ex.message = (
            f"CoM set to ({com[0]:.3f}, {com[1]:.3f}) m, velocity ({(tip - com)[0] * self.ex.omega0:.3f}, {(tip - com)[1] * self.ex.omega0:.3f}) m/s."
        )
        self.redraw()

    def _on_preset(self, event: Any) -> None:
        if self._syncing:
            return
        params = Parameters.from_preset(event.new)
        try:
            new = Explorer(params, self.ex.kind)
            new.options = self.ex.options
            new.reset()
            self.ex = new
        except (CapturabilityError, ValueError, TypeError) as exc:
            self._show_error(self._explain(exc))
            return
        self._sync_widgets()
        self._recentre()
        self._show_error("")
        self.redraw()

    def _on_apply(self) -> None:
        cur = self.ex.params
        # keep the exact value of a parameter whose (rounded) field was not edited
        vals: dict[str, Any] = {k: (getattr(cur, k) if w.value == round(float(getattr(cur, k)), 6) else w.value) for k, w in self.w_params.items()}
        vals["allow_long_lunge"] = bool(self.w_long.value)
        vals["preset"] = self.w_preset.value
        try:
            params = Parameters.from_dict(vals, base=self.ex.params)
            self.ex.set_params(params)
        except (CapturabilityError, ValueError, TypeError) as exc:
            self._show_error(self._explain(exc))
            return
        self._show_error("")
        self.ex.message = "Parameters applied."
        self.redraw()

    def _read_file(self, value: Any, what: str) -> Any:
        raw = bytes(value)
        if len(raw) > MAX_FILE_BYTES:
            raise InvalidParameterError(what, f"the {what} file has {len(raw)} bytes; at most {MAX_FILE_BYTES} are read")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise InvalidParameterError(what, f"the {what} file is not UTF-8 text (JSON)") from None
        return parse_json(what, text)

    def _on_load_stones(self, event: Any) -> None:
        if not event.new:
            return
        try:
            data = self._read_file(event.new, "stones")
            if isinstance(data, dict):
                data = data.get("footholds", data.get("stones"))
            if not isinstance(data, list):
                raise ValueError('a stones file holds a list of polygons [[x, y], ...] (m) or {"footholds": [...]}')
            stones = []
            for poly in data:
                before = len(self.ex.footholds)
                self.ex.add_foothold(poly)
                stones.append(self.ex.footholds.pop(before))
        except Exception as exc:
            self._show_error(f"Could not load the stepping stones: {self._explain(exc)}")
            return
        self.ex.footholds.extend(stones)
        self.ex.message = f"{len(stones)} stepping stones loaded."
        self._show_error("")
        self.redraw()

    def _on_load_state(self, event: Any) -> None:
        if not event.new:
            return
        try:
            data = self._read_file(event.new, "state")
            self.ex.load_dict(data)
        except Exception as exc:
            self._show_error(f"Could not load the state: {self._explain(exc)}")
            return
        self._show_error("")
        self.ex.message = "State loaded."
        self._sync_widgets()
        self._recentre()
        self.redraw()

    def _sync_widgets(self) -> None:
        ex = self.ex
        self._syncing = True
        try:
            foot, rm = flags_of_kind(ex.kind)
            self.w_foot.value, self.w_rm.value = foot, rm
            self.w_preset.value = ex.params.preset
            for k, w in self.w_params.items():
                w.value = round(float(getattr(ex.params, k)), 6)
            self.w_long.value = ex.params.allow_long_lunge
            self.w_opt_cop.value, self.w_opt_yaw.value = ex.options.optimal_cop, ex.options.optimal_yaw
            self.w_auto.value, self.w_opt_lunge.value = ex.options.auto_capture, ex.options.optimal_lunge
            self.w_use_stones.value = ex.options.use_footholds
            self.w_stones_all.value = "every step" if ex.options.stones_every_step else "next step only"
            self.w_speed.value = min(max(float(ex.options.speed), 0.05), 2.0)
            self.w_lunge_angle.value = round(float(ex.options.lunge_angle) % (2 * math.pi), 4)
            self.w_model_label.object = self._model_html()
        finally:
            self._syncing = False

    def _recentre(self) -> None:
        span = 1.6 * self.ex.model.l_max + self.ex.model.z0 * 0.2
        cx, cy = float(self.ex.sim.ankle[0]), float(self.ex.sim.ankle[1])
        self.x_range.update(start=cx - span, end=cx + span)
        self.y_range.update(start=cy - span, end=cy + span)

    def _export(self, fmt: str) -> io.BytesIO:
        xr = (float(cast(float, self.x_range.start)), float(cast(float, self.x_range.end)))
        yr = (float(cast(float, self.y_range.start)), float(cast(float, self.y_range.end)))
        data = render_view(self.ex, xr, yr, fmt)
        return io.BytesIO(data)

    def _export_json(self) -> io.BytesIO:
        return io.BytesIO(self.ex.to_json().encode("utf-8"))

    # ------------------------------------------------------------------ drawing
    def redraw(self, update_url: bool = True, panes: bool = True) -> None:
        """Ask for the view to be redrawn: once, on the server's next tick, however many inputs arrive before.

        Inputs change the state at once (cheap); the costly part (regions, serialisation) runs
        once per burst of queued input of this session: the latest state wins.
        """
        if self.doc is None:
            self._draw(update_url, panes)
            return
        if self._pending is not None:
            self._pending["url"] |= update_url
            self._pending["panes"] |= panes
            return
        self._pending = {"url": update_url, "panes": panes}
        self._t_req = time.time()
        # scheduled on the IO loop itself: a Bokeh next-tick callback added while Panel holds the document
        # (during a widget event) can be dropped with the held events
        from tornado.ioloop import IOLoop

        IOLoop.current().add_callback(self._flush_locked)

    async def _flush_locked(self) -> None:
        if self._pending is not None:
            await self._when_released(self._flush, "redraw", on_drop=self._drop_pending)

    def _drop_pending(self) -> None:
        self._pending = None

    async def _when_released(self, fn: Any, what: str, on_drop: Any = None) -> None:
        """Run ``fn()`` under the session's document lock, once Panel no longer holds the document.

        While Panel is between the steps of a widget event it holds the document, and changes made then
        could be dropped with its held events: come back every 2 ms until it lets go. Nothing is run when the
        session has ended; when it ends during the call, ``on_drop()`` is called instead.
        """
        import asyncio

        while True:
            ctx = self.doc.session_context if self.doc is not None else None
            if ctx is None:
                return
            if self.doc.callbacks.hold_value is None:
                break
            await asyncio.sleep(0.002)
        try:
            await ctx.with_locked_document(lambda _doc: fn())
        except Exception as exc:  # the session ended meanwhile
            LOG.debug("explorer: %s dropped (%s)", what, type(exc).__name__)
            if on_drop is not None:
                on_drop()

    def _flush(self) -> None:
        want, self._pending = self._pending, None
        if want is None:
            return
        self._t_flush = time.time()
        try:
            with set_curdoc(self.doc):
                self._draw(want["url"], want["panes"])
        except Exception as exc:
            self._show_error(self._explain(exc))

    def _draw(self, update_url: bool = True, panes: bool = True, anim: bool = False) -> None:
        """Push the current simulation state to the plot (and the panels when ``panes``).

        Only the sources and texts that changed are sent, all in one message (the ``frame``
        source's JSON text, applied in the browser by :data:`FRAME_JS`).
        """
        self.redraws += 1
        ex = self.ex
        ex.display_tol = self._chord_tol()
        R = ex.regions()
        data: dict[str, dict[str, Any]] = {}
        for n in N_VALUES:
            polys = R.polygons.get(n, [])
            data[f"region_{KEY[n]}"] = {
                "xs": [[[list(r[0]) for r in poly] for poly in polys]] if polys else [],
                "ys": [[[list(r[1]) for r in poly] for poly in polys]] if polys else [],
            }
            lines = R.lines.get(n, [])
            data[f"region_line_{KEY[n]}"] = {"xs": [ln[0] for ln in lines], "ys": [ln[1] for ln in lines]}
        data["footholds"] = {"xs": [p[:, 0].tolist() for p in ex.footholds], "ys": [p[:, 1].tolist() for p in ex.footholds]}
        plan = None if getattr(self, "running", False) else ex.plan()  # drawn while paused (a MIP per state)
        if plan is not None and plan.n_steps:
            pts = [np.asarray(ex.sim.ankle, dtype=float), *plan.footholds]
            data["plan"] = {"x": [float(q[0]) for q in pts], "y": [float(q[1]) for q in pts],
                            "label": [""] + [str(i + 1) for i in range(plan.n_steps)]}
        else:
            data["plan"] = {"x": [], "y": [], "label": []}
        draft = self._draft + self._draft[:1] if len(self._draft) > 2 else self._draft
        data["stone_draft"] = {"x": [q[0] for q in draft], "y": [q[1] for q in draft]}
        fps = [ex.foot_world(a, y) for a, y in ex.sim.footprints]
        data["footprints"] = {"xs": [f[:, 0].tolist() for f in fps if len(f) > 1], "ys": [f[:, 1].tolist() for f in fps if len(f) > 1]}
        data["footprint_points"] = {"x": [float(f[0, 0]) for f in fps if len(f) == 1], "y": [float(f[0, 1]) for f in fps if len(f) == 1]}
        fw = ex.foot_world()
        data["foot"] = {"x": fw[:, 0].tolist(), "y": fw[:, 1].tolist()} if len(fw) > 1 else {"x": [], "y": []}
        a = ex.sim.ankle
        data["step_circle"] = {"x": [float(a[0])], "y": [float(a[1])], "r": [ex.model.l_max]}
        stream: dict[str, dict[str, Any]] = {}
        trail = self._trail_update()
        if isinstance(trail, list):
            self._sent.pop("trail", None)  # the browser's trail grows by streams: a later whole trail always goes out
            if trail:
                stream["trail"] = {"x": [q[0] for q in trail], "y": [q[1] for q in trail]}
        else:
            data["trail"] = trail
        lx, ly = icp_line(ex)
        data["icp_line"] = {"x": lx, "y": ly}
        com, icp, cop, cmp = ex.sim.com, ex.icp(), ex.sim.cop, ex.cmp()
        data["velocity"] = {"x0": [float(com[0])], "y0": [float(com[1])], "x1": [float(icp[0])], "y1": [float(icp[1])]}
        pend = ex.sim.pending
        data["pending"] = {"x": [float(pend[0])], "y": [float(pend[1])]} if pend is not None else {"x": [], "y": []}
        for nm, pt in (("cop", cop), ("cmp", cmp), ("icp", icp), ("com", com)):
            data[nm] = {"x": [float(pt[0])], "y": [float(pt[1])]}
        data["handles"] = {"x": [float(com[0]), float(icp[0])], "y": [float(com[1]), float(icp[1])]}
        texts = self._texts(R) if panes else {}
        self._syncing = True
        try:
            changed = {k: d for k, d in data.items() if self._sent.get(k) != d}
            tchanged = {k: t for k, t in texts.items() if self._sent.get("text:" + k) != t}
            self._sent.update(changed)
            self._sent.update({"text:" + k: t for k, t in tchanged.items()})
            if changed or tchanged or stream:
                self._send(changed, tchanged, stream, anim=anim)
            if panes:
                self._apply_hint()
                self._apply_widgets()
        finally:
            self._syncing = False
        if update_url:
            self._update_url()

    def _trail_update(self) -> list[tuple[float, float]] | dict[str, list[float]]:
        """The CoM trail to send: the points added since the last redraw (a list, streamed), or all of it (a dict).

        The trail only grows at its end (and loses its oldest points beyond ``TRAIL_MAX``); a new
        list (reset, a loaded state) is sent whole. Streaming keeps an animation frame small
        however long the trail is.
        """
        tr = self.ex.sim.trail
        last = tr[-1] if tr else None
        if self._live and self._trail_obj is tr and self._trail_last is not None and last is not None:
            n = self._trail_len
            new: list[tuple[float, float]] | None = None
            if n <= len(tr) < TRAIL_MAX and n >= 1 and tr[n - 1] == self._trail_last:
                new = tr[n:]
            else:  # at the length limit: find the last point sent near the end
                k = next((j for j in range(min(len(tr), 256)) if tr[-1 - j] == self._trail_last), None)
                new = tr[len(tr) - k:] if k is not None else None
            if new is not None:
                self._trail_len, self._trail_last = len(tr), last
                return list(new)
        self._trail_obj, self._trail_len, self._trail_last = tr, len(tr), last
        return {"x": [q[0] for q in tr], "y": [q[1] for q in tr]}

    def _send(self, changed: dict[str, dict[str, Any]], texts: dict[str, str], stream: dict[str, dict[str, Any]] | None = None,
              anim: bool = False) -> None:
        """Apply the changed sources and texts: one message to a live page, or directly before it is shown."""
        if not self._live:
            for name, d in changed.items():
                self.src[name].data = d
            for name, t in texts.items():
                self._text_models[name].text = t
            return
        msg: dict[str, Any] = {"src": changed, "text": texts}
        if stream:
            msg["stream"] = stream
            msg["rollover"] = TRAIL_MAX
        if anim:
            msg["seq"] = self.frames_sent + 1
            self._in_flight.append((self.frames_sent + 1, time.perf_counter()))
        if TIMING:
            msg["ts"] = [self._t_req * 1000.0, self._t_flush * 1000.0, time.time() * 1000.0]
            msg["tseq"] = self.frames_sent + 1
        try:
            payload = json.dumps(msg, separators=(",", ":"), allow_nan=False)
        except ValueError:  # a non-finite number (a state far out): JSON has no NaN, the browser reads null
            payload = json.dumps(_finite(msg), separators=(",", ":"), allow_nan=False)
        self.frames_sent += 1
        self.frame.data = {"json": [payload], "seq": [self.frames_sent]}

    def _chord_tol(self) -> float:
        """Chord tolerance of the drawn regions (m): :data:`CHORD_TOL_PX` pixels of the current view, rounded down
        to a power of 2 (zooming by less than a factor of 2 does not recompute the regions)."""
        try:
            span = float(cast(float, self.x_range.end)) - float(cast(float, self.x_range.start))
        except (TypeError, ValueError):
            span = float("nan")
        ref = self.ex.model.l_max
        if not (math.isfinite(span) and span > 0):
            span = 3.6 * ref
        raw = min(CHORD_TOL_PX * span / PLOT_SIZE, 0.02 * ref)
        return float(2.0 ** math.floor(math.log2(raw))) if raw > 0 else 1e-4 * ref

    def _on_range(self, _attr: str, _old: Any, _new: Any) -> None:
        """Zoom: redraw only when the regions' chord tolerance changes (a factor of 2 in scale)."""
        if self._live and self._chord_tol() != self.ex.display_tol:
            self.redraw(update_url=False, panes=False)

    def _apply_widgets(self) -> None:
        ex = self.ex
        self.w_lunge.disabled = not (ex.model.has_reaction_mass and ex.sim.lunge.status == "available")
        self.w_lunge_angle.disabled = self.w_opt_lunge.value

    def _texts(self, R: Any) -> dict[str, str]:
        """The panel texts (the server's own markup; user-supplied text never reaches them unescaped)."""
        s = self.ex.sim
        status = "falling" if s.fell else ("running" if self.running else "paused")
        clock = (f'<span id="clock" data-time="{s.t:.6f}" data-stance="{s.stance}" data-frames="{self.frames}">'
                 f"t = <b>{s.t:.2f} s</b> &nbsp; stance <b>{s.stance}</b> &nbsp; ({status})</span>")
        return {"clock": clock, "info": self._info_html(R)}

    def _apply_hint(self) -> None:
        ex = self.ex
        if ex.message:
            self.w_hint.set(ex.message, "warning" if "refused" in ex.message else "info")
        else:
            self.w_hint.set(HELP, "info")

    def _info_html(self, R: Any) -> str:
        ex = self.ex
        d_n, d_inf = ex.limits()
        try:
            steps_txt = _steps_text(ex.steps_needed())
        except Exception as exc:  # the library could not answer for this state: say so, keep the page
            LOG.warning("explorer: steps_to_capture failed (%s)", type(exc).__name__)
            steps_txt = "—"
        icp = ex.icp()
        dist = float(np.linalg.norm(icp - ex.sim.ankle))
        head = "".join(f"<th>d<sub>{i}</sub></th>" for i in range(len(d_n))) + "<th>d<sub>∞</sub></th>"
        row = "".join(f'<td id="d-{i}">{_fmt(d)}</td>' for i, d in enumerate(d_n)) + f'<td id="d-inf">{_fmt(d_inf)}</td>'
        mhead = "".join(f"<th>N = {n_label(n)}</th>" for n in N_VALUES)
        mrow = "".join(f'<td id="margin-{KEY[n]}" data-value="{R.margins.get(n, 0.0):.9g}">{_fmt(R.margins.get(n, 0.0))}</td>' for n in N_VALUES)
        lunge = ex.sim.lunge.status if ex.model.has_reaction_mass else "—"
        err = f'<div id="region-error" style="color:#b00">{html.escape(cut(R.error, 200))}</div>' if R.error else ""
        return (
            f"<div><b>Capture limits</b> (m): <table><tr>{head}</tr><tr>{row}</tr></table>"
            f"<b>Capturability margins</b> (region areas, m²): <table><tr>{mhead}</tr><tr>{mrow}</tr></table>"
            f'<p>non-empty regions: <b id="region-count">{R.count}</b> &nbsp; steps needed: <b id="steps-needed">{steps_txt}</b>'
            f' &nbsp; |ICP − ankle| = <span id="icp-distance">{_fmt(dist)}</span> m &nbsp; lunge: <span id="lunge-status">{lunge}</span></p>'
            f'<p style="font-size:12px">CoM (<span id="com-pos">{_fmt(ex.sim.com[0])}, {_fmt(ex.sim.com[1])}</span>) m, '
            f'velocity ({_fmt(ex.sim.vel[0])}, {_fmt(ex.sim.vel[1])}) m/s, ICP (<span id="icp-pos">{_fmt(icp[0])}, {_fmt(icp[1])}</span>) m, '
            f'CoP (<span id="cop-pos">{_fmt(ex.sim.cop[0])}, {_fmt(ex.sim.cop[1])}</span>) m, '
            f'ankle (<span id="ankle-pos">{_fmt(ex.sim.ankle[0])}, {_fmt(ex.sim.ankle[1])}</span>) m</p>{err}</div>'
        )

    def _update_url(self) -> None:
        """The share field (and, in the browser, the address bar) holds the query that reproduces the view."""
        q = "?" + urlencode(self.ex.to_query())
        if q != self.w_share.value:
            self.w_share.value = q

    def servable(self) -> Any:
        return self.layout

    def close(self) -> None:
        """The session ended: stop the animation and drop the references to its data."""
        self.running = False
        BUDGET.running.discard(self)
        if self._cb is not None:
            with contextlib.suppress(Exception):
                self._cb.stop()
            self._cb = None
        self._pending = None
        self._sent.clear()
        self.ex.sim.trail.clear()


@contextlib.contextmanager
def _bokeh_hold(doc: Any) -> Any:
    """Bokeh's own ``Document.hold("combine")`` (the changes go out in one message through the session).

    Not ``pn.io.hold``: outside Panel's own callbacks that enters Panel's ``unlocked`` mode,
    which writes to the websocket itself and, when a write is still in progress (a busy
    animation), queues the message in a way that can leave it, and every later update of
    the session, unsent (Panel 1.9.6: the page froze after Pause under load).
    """
    if doc is None or doc.session_context is None or doc.callbacks.hold_value is not None:
        yield
        return
    doc.hold("combine")
    try:
        yield
    finally:
        doc.unhold()


class _Trimmer:
    """After sessions close, collect their garbage and return the freed memory to the system (once per burst)."""

    def __init__(self) -> None:
        self.scheduled = False

    def session_closed(self, app: ExplorerApp) -> None:
        app.close()
        if self.scheduled:
            return
        self.scheduled = True
        try:
            from tornado.ioloop import IOLoop

            IOLoop.current().call_later(2.0, self._run)
        except Exception:
            self._run()

    def _run(self) -> None:
        self.scheduled = False
        release_memory()


TRIMMER = _Trimmer()


def create_app() -> Any:
    """Build one session's page (Panel calls this once per browser session).

    Whatever the URL holds, the page opens: a query that cannot be used is reported in it
    (as text) above the default view, and an unexpected failure shows a short notice; a
    traceback never reaches the page (it goes to the server's log).
    """
    args = pn.state.session_args if pn.state.curdoc is not None and pn.state.curdoc.session_context is not None else {}
    try:
        app = ExplorerApp(dict(args))
    except Exception as exc:
        LOG.error("explorer: the page failed for this URL (%s)", type(exc).__name__, exc_info=exc)
        try:
            app = ExplorerApp({})
            app._show_error(f"Could not use the URL (internal error, {type(exc).__name__}). Showing the default view instead.")
        except Exception as exc2:
            LOG.error("explorer: the default page failed (%s)", type(exc2).__name__, exc_info=exc2)
            return pn.pane.Bokeh(Div(text="The explorer could not start (internal error; see the server's log).", render_as_text=True))
    doc = pn.state.curdoc
    if doc is not None:
        doc.title = "capturability explorer"
        doc.js_on_event("document_ready", app.right_click_js)
        if doc.session_context is not None:
            ref = weakref.ref(app)

            def closed(_ctx: Any) -> None:
                a = ref()
                if a is not None:
                    TRIMMER.session_closed(a)

            doc.on_session_destroyed(closed)
    return app.servable()
