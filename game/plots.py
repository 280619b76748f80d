"""The figures of a scenario run, as PNG files (matplotlib's Agg canvas: no display, no pyplot).

    from game.plots import save_plots
    paths = save_plots(result.trace, level, out_dir, truth=result.truth, title="straight")

| file                 | shows                                                                        |
|----------------------|------------------------------------------------------------------------------|
| contact_timeline.png | the paper's Fig. 3: contact frames of each foot on a time axis (the user's,  |
|                      | detected; the performer's true ones; the avatar's mocap ones), run starts    |
| blend_weights.png    | the splice's transition weight and the blend weights of the examples         |
| path.png             | top-down: obstacles, goal, waypoints, the path walked and the footprints     |
|                      | (the paper's Figs. 10 and 11)                                                |
| speed.png            | target and achieved speed over time, the gait state shaded                   |
| standing_feet.png    | top-down: the standing feet's paths in the longest spells of puppetry, as   |
|                      | the puppet had them and as shown (grounded), in cm                          |

Top-down views are seen from above: +Z up the page and therefore +X to the *left* (a right-handed
frame with +Y toward the viewer), so a character's left turn bends the path to the left.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from game.level import Level
    from game.trace import Trace

STATE_COLOURS = {"walking": "#cfe8cf", "running": "#f5d2b8"}
FOOT_COLOURS = ("#1f77b4", "#d62728")          # left, right
PLOT_FILES = ("contact_timeline.png", "blend_weights.png", "path.png", "speed.png", "standing_feet.png")
STANDING_SPELLS = 3             # standing_feet.png shows at most this many spells of puppetry
STANDING_MIN_S = 0.5            # ... each at least this long


def _figure(width: float, height: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[(first, last)] frame ranges where a boolean array (F,) is true."""
    x = np.concatenate([[0], np.asarray(mask, dtype=int), [0]])
    d = np.diff(x)
    return list(zip(np.flatnonzero(d == 1).tolist(), (np.flatnonzero(d == -1) - 1).tolist(), strict=True))


def _bars(ax: Axes, t: np.ndarray, mask: np.ndarray, y: float, height: float, dt: float, **kw: Any) -> None:
    spans = [(t[a] - dt / 2, t[b] - t[a] + dt) for a, b in runs(mask)]
    if spans:
        ax.broken_barh(spans, (y - height / 2, height), **kw)


ACTION_COLOUR = "#8e24aa"       # the actions the character played (docs/actions.md)


def _shade_states(ax: Axes, trace: Trace) -> None:
    for state, colour in STATE_COLOURS.items():
        for a, b in runs(trace.state == state):
            ax.axvspan(trace.t[a] - trace.dt / 2, trace.t[b] + trace.dt / 2, color=colour, zorder=0, lw=0)
    _mark_actions(ax, trace)


def action_spans(trace: Trace) -> list[tuple[str, int, int]]:
    """(name, first tick, last tick) of every action the character played."""
    if trace.action is None:
        return []
    out = []
    for a, b in runs(trace.action != ""):
        starts = [a, *[k for k in np.flatnonzero(trace.action_started[a:b + 1]) + a if k > a], b + 1]
        out += [(str(trace.action[s]), s, e - 1) for s, e in zip(starts[:-1], starts[1:], strict=True)]
    return out


def _mark_actions(ax: Axes, trace: Trace) -> None:
    """Each action played: hatched over its span, named at its start."""
    for name, a, b in action_spans(trace):
        ax.axvspan(trace.t[a] - trace.dt / 2, trace.t[b] + trace.dt / 2, facecolor="none", edgecolor=ACTION_COLOUR,
                   hatch="///", lw=0.0, zorder=0.5)
        ax.annotate(name, (trace.t[a], 1.0), xycoords=("data", "axes fraction"), xytext=(2, -2),
                    textcoords="offset points", va="top", fontsize=7, color=ACTION_COLOUR)


def contact_timeline(trace: Trace, truth: Any = None, title: str = "") -> Figure:
    """The paper's Fig. 3: per foot, the frames in contact (constraint frames) on a time axis, and
    the start of each contact run (t_l, t_r: the landings the recogniser reads)."""
    fig = _figure(10, 3.8)
    ax = fig.add_subplot()
    _shade_states(ax, trace)
    rows = []
    y = 0.0
    for side, name in enumerate(("left", "right")):
        colour = FOOT_COLOURS[side]
        if truth is not None and len(truth.t):
            _bars(ax, np.asarray(truth.t), np.asarray(truth.contact)[:, side], y, 0.25, 1.0 / 30.0,
                  facecolors="#999999")
            rows.append((y, f"{name}: performer (truth)"))
            y += 0.5
        _bars(ax, trace.t, trace.in_contact[:, side], y, 0.35, trace.dt, facecolors=colour)
        starts = [trace.t[a] for a, _ in runs(trace.in_contact[:, side])]
        ax.plot(starts, np.full(len(starts), y + 0.24), "v", color=colour, ms=4)
        rows.append((y, f"{name}: user (detected)"))
        y += 0.5
        _bars(ax, trace.t, trace.mocap_contacts[:, side], y, 0.25, trace.dt, facecolors=colour, alpha=0.45)
        rows.append((y, f"{name}: avatar (mocap)"))
        y += 0.8
    ax.set_yticks([r[0] for r in rows], [r[1] for r in rows], fontsize=8)
    ax.set_ylim(-0.5, y - 0.3)
    ax.set_xlim(trace.t[0] if len(trace) else 0.0, trace.t[-1] if len(trace) else 1.0)
    ax.set_xlabel("time (s)   [shaded: walking green, running orange; hatched: actions; ▼ contact-run starts]")
    ax.set_title(f"{title}  foot contacts (constraint frames, paper Fig. 3)".strip())
    return fig


def blend_weights(trace: Trace, title: str = "") -> Figure:
    """The transition weight (0 puppetry, 1 lower body from mocap) and the examples' blend weights."""
    fig = _figure(10, 5)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(1, 2))
    for ax in (top, bottom):
        _shade_states(ax, trace)
    top.plot(trace.t, trace.weight, color="k", lw=1.2)
    top.set_ylabel("transition\nweight")
    top.set_ylim(-0.05, 1.05)
    top.set_title(f"{title}  splice weights".strip())
    w = np.where((trace.weight > 0)[:, None], trace.weights, np.nan)     # none while in puppetry
    for k in range(w.shape[1]):
        bottom.plot(trace.t, w[:, k], lw=1.0, label=f"example {k}")
    bottom.axhline(0.0, color="#666666", lw=0.6)
    bottom.set_ylabel("blend weight (eq. 6)\nof each example")
    bottom.set_xlabel("time (s)   [examples of the current lead foot's blend space]")
    if w.shape[1]:
        bottom.legend(fontsize=7, ncol=min(w.shape[1], 6), loc="center right")
    return fig


def _top_down_obstacles(ax: Axes, level: Level) -> None:
    from matplotlib.patches import Circle, Polygon

    lo, hi = level.bounds
    ax.add_patch(Polygon([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]], closed=True,
                         fill=False, ec="#777777", lw=0.8))
    for poly, owner in zip(level.footprints, level.owner, strict=True):
        ob = level.obstacles[int(owner)]
        colour = getattr(ob, "color", (0.5, 0.5, 0.5))
        ax.add_patch(Polygon(np.asarray(poly), closed=True, fc=colour, ec="k", lw=0.5, alpha=0.85))
    if level.spec.goal is not None:
        g = level.spec.goal
        ax.add_patch(Circle(g.center, g.radius, fc="#ffd54f", ec="#b8860b", alpha=0.6, lw=1.0))
    pts = np.asarray(level.spec.waypoints.points, dtype=float).reshape(-1, 2)
    if len(pts):
        ax.plot(pts[:, 0], pts[:, 1], "o", mfc="none", mec="#1565c0", ms=7, label="waypoints")


def path(trace: Trace, level: Level | None, title: str = "", radius: float = 0.25) -> Figure:
    """Top-down (seen from above: +X to the left): obstacles, goal, waypoints, the path walked by
    gait state, the character's disc at the start and the end, and the stance footprints."""
    from matplotlib.patches import Circle

    fig = _figure(7, 7)
    ax = fig.add_subplot()
    if level is not None:
        _top_down_obstacles(ax, level)
    p = trace.root_position
    ax.plot(p[:, 0], p[:, 2], color="#444444", lw=0.8, zorder=3)
    for state, colour in (("walking", "#2e7d32"), ("running", "#e65100")):
        m = trace.state == state
        ax.plot(np.where(m, p[:, 0], np.nan), np.where(m, p[:, 2], np.nan), color=colour, lw=2.0, zorder=4,
                label=state)
    for k, (name, a, _) in enumerate(action_spans(trace)):
        ax.plot(p[a, 0], p[a, 2], "*", color=ACTION_COLOUR, ms=11, zorder=7, label="action" if k == 0 else None)
        ax.annotate(name, (p[a, 0], p[a, 2]), xytext=(4, 4), textcoords="offset points", fontsize=7,
                    color=ACTION_COLOUR, zorder=7)
    for side in (0, 1):
        planted = trace.mocap_contacts[:, side] & (trace.state != "puppetry")
        f = trace.feet[planted, side]
        ax.plot(f[:, 0], f[:, 2], ".", color=FOOT_COLOURS[side], ms=2, zorder=5,
                label=("left" if side == 0 else "right") + " stance foot")
    if len(p):
        for q, face, name in ((p[0], "#90caf9", "start"), (p[-1], "#ef9a9a", "end")):
            ax.add_patch(Circle((q[0], q[2]), radius, fc=face, ec="k", lw=0.8, zorder=6, label=name))
    ax.set_aspect("equal")
    ax.invert_xaxis()                           # seen from above: +X is to the left
    if level is not None:
        lo, hi = level.bounds
        ax.set_xlim(hi[0] + 0.5, lo[0] - 0.5)
        ax.set_ylim(lo[1] - 0.5, hi[1] + 0.5)
    ax.set_xlabel("x (m)  (seen from above: +X to the left)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"{title}  path (paper Figs. 10, 11)".strip())
    ax.legend(fontsize=7, loc="best")
    return fig


def speed(trace: Trace, title: str = "") -> Figure:
    """Target (what the stepping asks for) and achieved root speed over time."""
    fig = _figure(10, 3.6)
    ax = fig.add_subplot()
    _shade_states(ax, trace)
    ax.plot(trace.t, trace.target_speed, color="#1565c0", lw=1.4, label="target")
    ax.plot(trace.t, trace.root_speed, color="#c62828", lw=1.0, label="achieved (root)")
    ax.set_xlabel("time (s)   [shaded: walking green, running orange; hatched: actions]")
    ax.set_ylabel("speed (m/s)")
    ax.set_ylim(bottom=0.0)
    ax.set_title(f"{title}  target vs achieved speed".strip())
    ax.legend(fontsize=8, loc="upper right")
    return fig


def standing_feet(trace: Trace, title: str = "") -> Figure:
    """Top-down (+X to the left) paths of the soles in the longest spells of puppetry, each foot
    round its own mean, in cm: as the puppet had them (before grounding: the sensor's jitter the
    user's standing feet carry) and as shown (the lock holds the feet the user has down); a panel
    per spell, the planted feet's median speed of both in the legend."""
    from game.motion import metrics

    fig = _figure(11, 4.2)
    spells = [(a, b) for a, b in runs(trace.state == "puppetry") if (b - a + 1) * trace.dt >= STANDING_MIN_S]
    spells = sorted(sorted(spells, key=lambda r: r[0] - r[1])[:STANDING_SPELLS])
    before = trace.feet_animated if trace.feet_animated is not None else trace.feet
    if not spells:
        ax = fig.add_subplot()
        ax.text(0.5, 0.5, "no spell of puppetry", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
        return fig
    for n, (a, b) in enumerate(spells):
        ax = fig.add_subplot(1, len(spells), n + 1)
        sel = np.zeros(len(trace), dtype=bool)
        sel[a:b + 1] = True
        for side in (0, 1):
            name = "left" if side == 0 else "right"
            centre = trace.feet[a:b + 1, side][:, [0, 2]].mean(axis=0)
            looks = ((before, {"color": FOOT_COLOURS[side], "lw": 0.7, "alpha": 0.45, "ls": "--"}, "before"),
                     (trace.feet, {"color": FOOT_COLOURS[side], "lw": 1.6}, "shown"))
            for soles, style, what in looks:
                q = 100.0 * (soles[a:b + 1, side][:, [0, 2]] - centre)
                planted = np.zeros_like(trace.in_contact)
                planted[:, side] = trace.in_contact[:, side]
                v = 100.0 * metrics.planted_speeds(soles, trace.dt, planted, sel)
                med = f"{np.median(v):.2f} cm/s" if len(v) else "-"
                ax.plot(q[:, 0] + (6.0 if side == 0 else -6.0), q[:, 1], label=f"{name} {what} (planted {med})",
                        **style)
        ax.set_aspect("equal")
        ax.invert_xaxis()
        ax.set_xlabel("x (cm; feet 12 cm apart)  +X to the left")
        ax.set_ylabel("z (cm)")
        ax.set_title(f"{trace.t[a]:.1f}-{trace.t[b]:.1f} s", fontsize=9)
        ax.legend(fontsize=6, loc="upper right")
    fig.suptitle(f"{title}  standing feet, before and after grounding".strip())
    return fig


def save_plots(trace: Trace, level: Level | None, out_dir: str | Path, truth: Any = None, title: str = "",
               radius: float = 0.25) -> list[Path]:
    """Write the PNGs (PLOT_FILES) into out_dir; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = (contact_timeline(trace, truth, title), blend_weights(trace, title), path(trace, level, title, radius),
               speed(trace, title), standing_feet(trace, title))
    paths = []
    for name, fig in zip(PLOT_FILES, figures, strict=True):
        fig.savefig(out / name)
        paths.append(out / name)
    return paths
