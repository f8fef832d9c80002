#!/usr/bin/python3
"""Turns a run folder into the paper's Figures 5-11 and a Markdown report.

Input: a run folder written by bsw_simulate or bsw_monitor (README.md, "Run folder"): agents.csv,
  edges.csv, summary.json and scenario.yaml, read and validated by bsw_runfolder.py beside this
  file (the one Python reader of the format, shared with the tests: its columns and version).
  Every number of the scenario comes from summary.json (resolved_scenario: the scenario as loaded,
  defaults applied); scenario.yaml is never parsed, only printed as text in the appendix.
Output (in RUN_DIR, or in --out DIR):
  figures/fig05_trajectories.png ... figures/fig11_euler_angles.png, figures/graph.png, each
      FIG_PIXELS in size (Sial et al., Drones 2022, Figures 5-11, and the graph at the last sample)
  figures/animation.gif, with --animate: the formation in motion
  report.md      the result, the per-phase table (numbers exactly as in summary.json), the run, the
      scenario's parameters as resolved, the graph and its checks, every agent's gaps, the figures,
      and scenario.yaml's text.

Every row of both CSV files is validated first (bsw_runfolder.Run); a malformed folder is refused with exit status 2
and one line `report: error: FILE: PROBLEM` on stderr; a missing Python module exits 3. Series are
drawn from at most MAX_PLOT_SAMPLES samples. An agent absent at some sample times (lost, then
rejoined) shows as breaks in its lines and its edges', never as interpolated segments. The world
frame has z down: the figures plot altitude -z upwards.

Run it with Debian's interpreter: /usr/bin/python3 scripts/report.py RUN_DIR [--out DIR] [-q].
"""
import argparse
import math
import os
import sys
import time
import warnings

try:
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.ticker import MaxNLocator
    from mpl_toolkits.mplot3d.art3d import Line3DCollection
    # The run-folder reader shared with the tests: the column lists, the format version, the
    # validation and its error messages.
    from bsw_runfolder import Run, RunError
except ImportError as error:
    if error.name == "bsw_runfolder":
        sys.stderr.write("report: scripts/bsw_runfolder.py (the run-folder reader) is missing beside report.py\n")
        sys.exit(3)
    DEBIAN = {"numpy": "python3-numpy", "matplotlib": "python3-matplotlib", "mpl_toolkits": "python3-matplotlib"}
    package = DEBIAN.get((error.name or "").split(".")[0], "python3-matplotlib python3-numpy")
    sys.stderr.write(f"report: missing Python module '{error.name}': install Debian's {package} "
                     f"(scripts/setup.sh) and run with /usr/bin/python3\n")
    sys.exit(3)

FIG_SIZE_IN = (12.0, 7.0)
FIG_DPI = 100
FIG_PIXELS = (1200, 700)            # FIG_SIZE_IN * FIG_DPI: every PNG has exactly this size
MAX_PLOT_SAMPLES = 4000             # per time series; 3D trajectories use a quarter of it
MAX_LEGEND_AGENTS = 8               # above: summary bands instead of one line per agent
MAX_LEGEND_EDGES = 12               # above: summary bands instead of one line per edge
MAX_TABLE_ROWS = 60                 # agents and edges listed in the report before truncating
MAX_LABELLED_AGENTS = 100           # agent ids written in graph.png
MAX_YAML_LINES = 400                # of scenario.yaml in the report's appendix
SNAPSHOTS = 7                       # formation snapshots in Fig. 5
LOG_FLOOR = 1e-15                   # values below (exact zeros) are drawn here on log axes
ANIMATION_FRAMES = 120              # --animate: frames of figures/animation.gif, at 10 per second
ANIMATION_SIZE_IN = (6.4, 4.8)      # at FIG_DPI: 640x480 pixels
ANIMATION_TRAIL_S = 3.0             # each agent's recent path drawn behind it
PHASE_COLOURS = ("#e8eef8", "#f8efe2")
LEADER, FOLLOWER = "tab:red", "tab:blue"

FIGURES = (  # file, caption
    ("fig05_trajectories.png", "Fig. 5: 3D trajectories, the formation and its graph drawn at regular times "
     "(altitude −z upwards, y axis reversed so that the view is not mirrored); beside them the same snapshots "
     "in the formation's own frame, centroid at 0 and turned by the leaders' heading, where snapshots that "
     "coincide are a shape held"),
    ("fig06a_bearing_error.png", "Fig. 6a: bearing error ‖g_ij − R_d g*_ij‖ per edge, phases shaded, "
     "each phase's threshold dashed"),
    ("fig06b_position_error.png", "Fig. 6b: position error δ_i of each follower against its unique target"),
    ("fig07_attitude_error.png", "Fig. 7: relative attitude error ‖q_ij‖ per edge"),
    ("fig08_linear_velocity.png", "Fig. 8: linear velocity per agent, world frame (z down)"),
    ("fig09_angular_velocity.png", "Fig. 9: body angular velocity per agent"),
    ("fig10_quaternions.png", "Fig. 10: attitude quaternion q_WB per agent"),
    ("fig11_euler_angles.png", "Fig. 11: roll, pitch and (unwrapped) yaw per agent, ZYX convention"),
    ("graph.png", "The formation graph at the run's last sample: leaders, followers, edges"),
)
ACTUATOR_FIGURE = ("actuators.png", "The quadrotor's actuators per agent (actuators.csv): tilt, thrust and "
                   "torque applied, and the torque demanded, each limit dashed")


COMPARE_FIGURE = "compare_bearing_error.png"


def compare_caption(labels):
    return (f"The largest bearing error over the edges, {labels[0]} (left) beside {labels[1]} (right), "
            "on one log scale, phases shaded, each phase's threshold dashed")


def figures_of(run):
    """The figures a run gets: FIGURES, and the actuators' for a folder with actuators.csv."""
    return FIGURES + ((ACTUATOR_FIGURE,) if run.actuators is not None else ())


# ----------------------------------------------------------------------------- series helpers

def decimate(times, grids, limit=MAX_PLOT_SAMPLES):
    """At most `limit` samples: every stride-th one, NaN wherever any sample of its block is
    missing, so that a gap shorter than the stride still breaks the line."""
    starts = np.arange(0, len(times), max(1, math.ceil(len(times) / limit)))
    out = []
    for grid in grids:
        picked = grid[starts].copy()
        if len(starts) < len(times):
            picked[np.logical_or.reduceat(np.isnan(grid), starts, axis=0)] = np.nan
        out.append(picked)
    return times[starts], out


def gaps(times, present):
    """Per item, every run of samples it is missing: (item, first, last, count, before, after),
    indices into times, before/after None at the file's ends."""
    found = []
    for k in range(present.shape[1]):
        missing = np.concatenate(([False], ~present[:, k], [False])).astype(np.int8)
        edges = np.flatnonzero(np.diff(missing))
        for a, b in zip(edges[::2], edges[1::2]):
            found.append((k, a, b - 1, b - a, a - 1 if a > 0 else None, b if b < len(times) else None))
    return found


def euler_zyx_deg(qw, qx, qy, qz):
    """Roll, pitch and unwrapped yaw [deg] of R_WB = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll = np.arctan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx ** 2 + qy ** 2))
    pitch = np.arcsin(np.clip(2 * (qw * qy - qz * qx), -1, 1))
    yaw = np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy ** 2 + qz ** 2))
    for k in range(yaw.shape[1]):
        valid = ~np.isnan(yaw[:, k])
        yaw[valid, k] = np.unwrap(yaw[valid, k])
    return np.degrees(roll), np.degrees(pitch), np.degrees(yaw)


# ---------------------------------------------------------------------------------- figures

def new_figure(title, rows=1):
    fig, axes = plt.subplots(rows, 1, figsize=FIG_SIZE_IN, dpi=FIG_DPI, sharex=True, squeeze=False,
                             layout="constrained")
    fig.suptitle(title)
    return fig, list(axes[:, 0])


def save(fig, path):
    fig.savefig(path, dpi=FIG_DPI)      # no bbox_inches="tight": the size stays FIG_PIXELS
    plt.close(fig)


def shade_phases(ax, phases, t_range, names):
    for k, phase in enumerate(phases):
        a, b = max(phase["t_start"], t_range[0]), min(phase["t_end"], t_range[1])
        if b > a:
            ax.axvspan(a, b, color=PHASE_COLOURS[k % 2], lw=0, zorder=0)
            if names:
                ax.text((a + b) / 2, 1.01, phase["name"], transform=ax.get_xaxis_transform(),
                        ha="center", va="bottom", fontsize=8, color="0.35")
    ax.set_xlim(*t_range)


def draw_lines(ax, t, grid, labels, styles):
    for k, label in enumerate(labels):
        ax.plot(t, grid[:, k], lw=1.0, label=label, **styles[k])


def draw_bands(ax, t, grid, groups):
    """Per group (name, column mask, colour): median, min-max band and max over its columns."""
    for name, mask, colour in groups:
        if not mask.any():
            continue
        sub = grid[:, mask]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)      # all-NaN samples (gaps) stay NaN
            lo, med, hi = np.nanmin(sub, axis=1), np.nanmedian(sub, axis=1), np.nanmax(sub, axis=1)
        ax.fill_between(t, lo, hi, color=colour, alpha=0.25, lw=0, label=f"{name} ({mask.sum()}): min–max")
        ax.plot(t, med, color=colour, lw=1.2, label=f"{name}: median")
        ax.plot(t, hi, color=colour, lw=0.5, label=f"{name}: max")


class Series:
    """What one time-series figure draws: labels and styles per item, or groups for bands."""

    def __init__(self, labels, styles, groups, limit):
        self.labels, self.styles, self.groups = labels, styles, groups
        self.banded = len(labels) > limit

    def draw(self, ax, t, grid):
        if self.banded:
            draw_bands(ax, t, grid, self.groups)
        else:
            draw_lines(ax, t, grid, self.labels, self.styles)

    def note(self, what):
        return f" (summary bands over {len(self.labels)} {what})" if self.banded else ""


def agent_series(run, mask=None):
    ids, leader = run.agents.keys, run.agents.leader
    mask = np.ones(len(ids), dtype=bool) if mask is None else mask
    labels = [f"agent {a} ({'leader' if l else 'follower'})" for a, l, m in zip(ids, leader, mask) if m]
    styles = [{"ls": "--" if l else "-"} for l, m in zip(leader, mask) if m]
    groups = [("leaders", leader[mask], LEADER), ("followers", ~leader[mask], FOLLOWER)]
    return Series(labels, styles, groups, MAX_LEGEND_AGENTS)


def edge_series(run):
    labels = [f"edge {i}–{j}" for i, j in run.edges.pairs]
    return Series(labels, [{}] * len(labels), [("edges", np.ones(len(labels), dtype=bool), "tab:purple")],
                  MAX_LEGEND_EDGES)


def time_figure(path, title, t, panels, series, phases, log=False, decorate=None):
    """Stacked panels (grid, y label) over time, phases shaded, one legend on the first panel."""
    fig, axes = new_figure(title, len(panels))
    t_range = (float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    for k, (ax, (grid, ylabel)) in enumerate(zip(axes, panels)):
        shade_phases(ax, phases, t_range, names=k == 0)
        if log:
            ax.set_yscale("log")
            grid = np.maximum(grid, LOG_FLOOR)                  # NaN (gaps) stays NaN
        if np.isfinite(grid).any():
            series.draw(ax, t, grid)
        else:
            ax.text(0.5, 0.5, "no values in this run", transform=ax.transAxes, ha="center", color="0.4")
        ax.set_ylabel(ylabel)
        if decorate:
            decorate(ax)
        ax.grid(True, which="major", lw=0.3, alpha=0.5)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    axes[-1].set_xlabel("t [s]")
    save(fig, path)


def threshold_marks(phases, which):
    """Draws each phase's threshold (dashed) and summary.json's maximum at its end (x)."""
    def decorate(ax):
        labels = {"threshold": "threshold at phase end", "max": "max at phase end (summary.json)"}
        for phase in phases:
            if phase[f"threshold_{which}"] is not None:
                ax.hlines(phase[f"threshold_{which}"], phase["t_start"], phase["t_end"], colors="k",
                          linestyles="--", lw=0.9, label=labels.pop("threshold", None))
            if phase[f"max_{which}_end"] is not None:
                ax.plot(phase["t_end"], max(phase[f"max_{which}_end"], LOG_FLOOR), "kx", ms=7,
                        label=labels.pop("max", None))
    return decorate


def plot_error_figures(run, out, t, agent_grids, edge_t, edge_grids):
    name, phases = run.name, run.summary["phases"]
    edges = edge_series(run)
    bearing, attitude = edge_grids
    time_figure(os.path.join(out, "fig06a_bearing_error.png"),
                f"Fig. 6a: Bearing error per edge ‖g_ij − R_d g*_ij‖ — {name}{edges.note('edges')}",
                edge_t, [(bearing, f"bearing error [-] (log, zeros at {LOG_FLOOR:g})")], edges, phases, log=True,
                decorate=threshold_marks(phases, "bearing_error"))
    time_figure(os.path.join(out, "fig07_attitude_error.png"),
                f"Fig. 7: Relative attitude error per edge ‖q_ij‖ — {name}{edges.note('edges')}",
                edge_t, [(attitude, f"attitude error [-] (log, zeros at {LOG_FLOOR:g})")], edges, phases, log=True,
                decorate=threshold_marks(phases, "attitude_error"))
    followers = ~run.agents.leader
    series = agent_series(run, followers)
    time_figure(os.path.join(out, "fig06b_position_error.png"),
                f"Fig. 6b: Position error δ_i = ‖p_i − p*_i‖ per follower — {name}{series.note('followers')}",
                t, [(agent_grids["position_error"][:, followers], "position error δ_i [m] (log)")],
                series, phases, log=True)
    return {"fig06a_bearing_error.png": edges.banded, "fig07_attitude_error.png": edges.banded,
            "fig06b_position_error.png": series.banded}


def plot_state_figures(run, out, t, g):
    name, phases, series = run.name, run.summary["phases"], agent_series(run)
    note = series.note("agents")
    roll, pitch, yaw = euler_zyx_deg(g["qw"], g["qx"], g["qy"], g["qz"])
    figures = (
        ("fig08_linear_velocity.png", f"Fig. 8: Linear velocity per agent (world frame, z down) — {name}{note}",
         [(g["vx"], "v_x [m/s]"), (g["vy"], "v_y [m/s]"), (g["vz"], "v_z [m/s]")]),
        ("fig09_angular_velocity.png", f"Fig. 9: Angular velocity per agent (body frame FRD) — {name}{note}",
         [(g["wx"], "ω_x [rad/s]"), (g["wy"], "ω_y [rad/s]"), (g["wz"], "ω_z [rad/s]")]),
        ("fig10_quaternions.png", f"Fig. 10: Attitude quaternion q_WB per agent — {name}{note}",
         [(g[c], f"{c} [-]") for c in ("qw", "qx", "qy", "qz")]),
        ("fig11_euler_angles.png", f"Fig. 11: Euler angles per agent (ZYX, yaw unwrapped) — {name}{note}",
         [(roll, "roll [deg]"), (pitch, "pitch [deg]"), (yaw, "yaw [deg]")]),
    )
    for file, title, panels in figures:
        time_figure(os.path.join(out, file), title, t, panels, series, phases)
    return {file: series.banded for file, _, _ in figures}


def formation_at(run, s):
    """Positions (x, y, altitude) at sample s of the agents present, and the graph's segments."""
    a = run.agents
    index = {int(k): n for n, k in enumerate(a.keys)}
    p = np.column_stack([a.values["px"][s], a.values["py"][s], -a.values["pz"][s]])
    here = a.present[s]
    segments = [(p[index[i]], p[index[j]]) for i, j in run.graph_pairs
                if i in index and j in index and here[index[i]] and here[index[j]]]
    return p, here, segments


def draw_formation(ax, p, here, leader, segments, size):
    ax.add_collection3d(Line3DCollection(segments, colors="0.45", linewidths=0.8))
    for mask, colour, marker in ((here & leader, LEADER, "^"), (here & ~leader, FOLLOWER, "o")):
        ax.scatter(p[mask, 0], p[mask, 1], p[mask, 2], c=colour, marker=marker, s=size, depthshade=False)


def label_3d(ax, title):
    ax.set_title(title)
    ax.set_xlabel("x (forward) [m]")
    ax.set_ylabel("y (right) [m], reversed")
    ax.set_zlabel("altitude −z [m]")
    ax.invert_yaxis()               # (x, reversed y, −z) is right-handed: the view is not mirrored


def legend_handles(extra=()):
    return [Line2D([], [], color=LEADER, marker="^", ls="", label="leader"),
            Line2D([], [], color=FOLLOWER, marker="o", ls="", label="follower"),
            Line2D([], [], color="0.45", lw=0.8, label="graph edge")] + list(extra)


def legend_3d(ax, extra=()):
    ax.legend(handles=legend_handles(extra), loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)


def heading_at(run, s, here):
    """The formation's heading at sample s [rad]: the circular mean of the yaw of the leaders
    present (they track the desired heading psi_d; every agent present when no leader is)."""
    a = run.agents
    who = here & a.leader if (here & a.leader).any() else here
    qw, qx, qy, qz = (a.values[c][s][who] for c in ("qw", "qx", "qy", "qz"))
    yaw = np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    return math.atan2(np.sin(yaw).mean(), np.cos(yaw).mean())


def in_formation_frame(p, here, heading):
    """Positions (x, y, altitude) relative to the centroid of the agents present, turned by
    -heading about the vertical: x_F along the heading, y_F to its right, altitude up."""
    d = p - p[here].mean(axis=0)
    c, s = math.cos(heading), math.sin(heading)
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]])


def trajectory_figure(run):
    """Fig. 5: on the left the path in the world frame, the formation drawn at SNAPSHOTS regular
    times; on the right the same snapshots in the formation's own frame (centroid at 0, turned by
    the heading), where a formation metres across stays visible beside a flight of 100 m."""
    a = run.agents
    fig = plt.figure(figsize=FIG_SIZE_IN, dpi=FIG_DPI)
    ax = fig.add_axes((-0.04, 0.0, 0.54, 0.9), projection="3d")
    axf = fig.add_axes((0.5, 0.0, 0.42, 0.88), projection="3d")
    _, (x, y, z) = decimate(a.times, [a.values["px"], a.values["py"], a.values["pz"]], MAX_PLOT_SAMPLES // 4)
    individual = len(a.keys) <= MAX_LEGEND_AGENTS
    extra = [] if individual else [Line2D([], [], color=c, lw=0.5, label=f"{role} trajectories")
                                   for role, c in (("leader", LEADER), ("follower", FOLLOWER))]
    for k, (agent, leader) in enumerate(zip(a.keys, a.leader)):
        style = {"lw": 0.9} if individual else {"lw": 0.5, "alpha": 0.5, "color": LEADER if leader else FOLLOWER}
        line, = ax.plot(x[:, k], y[:, k], -z[:, k], **style)
        if individual:
            extra.append(Line2D([], [], color=line.get_color(), lw=0.9,
                                label=f"agent {agent} ({'leader' if leader else 'follower'})"))
    snaps = np.unique(np.searchsorted(a.times, np.linspace(a.times[0], a.times[-1], SNAPSHOTS)))
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(snaps)))
    index = {int(k): n for n, k in enumerate(a.keys)}
    framed, times = [], []
    # The later a snapshot, the stronger: a held shape ends drawn over the start's scatter.
    strength = np.linspace(0.25, 1.0, len(snaps))
    for s, colour, alpha in zip(snaps, colours, strength):
        p, here, segments = formation_at(run, s)
        draw_formation(ax, p, here, a.leader, segments, 18)
        if not here.any():
            continue
        top = np.argmax(np.where(here, p[:, 2], -np.inf))
        ax.text(p[top, 0], p[top, 1], p[top, 2], f"  t = {a.times[s]:g} s", fontsize=7, color="0.3")
        f = in_formation_frame(p, here, heading_at(run, s, here))
        pairs = [(f[index[i]], f[index[j]]) for i, j in run.graph_pairs
                 if i in index and j in index and here[index[i]] and here[index[j]]]
        axf.add_collection3d(Line3DCollection(pairs, colors=[colour], linewidths=0.4 + 0.8 * alpha, alpha=alpha))
        for mask, marker in ((here & a.leader, "^"), (here & ~a.leader, "o")):
            axf.scatter(f[mask, 0], f[mask, 1], f[mask, 2], color=colour, marker=marker, s=8 + 20 * alpha, alpha=alpha,
                        depthshade=False)
        framed.append(f[here])
        times.append(a.times[s])
    label_3d(ax, "the path, world frame")
    ax.legend(handles=legend_handles(extra), loc="upper left", bbox_to_anchor=(0.06, 1.0), fontsize=7)
    equal_axes(axf, np.vstack(framed) if framed else np.zeros((1, 3)))
    axf.set_title("the formation in its own frame: centroid at 0,\nturned by the leaders' heading", fontsize=10)
    axf.set_xlabel("x_F (heading) [m]")
    axf.set_ylabel("y_F (right) [m], reversed")
    axf.set_zlabel("altitude [m]")
    axf.invert_yaxis()
    axf.legend(handles=[Line2D([], [], color=c, marker="o", lw=0.8, label=f"t = {t:g} s") for c, t in zip(colours, times)]
               + [Line2D([], [], color="0.3", marker="^", ls="", label="leader"),
                  Line2D([], [], color="0.3", marker="o", ls="", label="follower")],
               loc="upper left", bbox_to_anchor=(1.0, 0.95), fontsize=7)
    fig.suptitle(f"Fig. 5: 3D trajectories of {run.name}, the formation at {len(snaps)} regular times "
                 f"(altitude −z up)")
    return fig


def plot_trajectories(run, out):
    save(trajectory_figure(run), os.path.join(out, "fig05_trajectories.png"))


def equal_axes(ax, points):
    """Equal scale on the three axes around the points (a flat axis gets half of the largest)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 0.5 * max((hi - lo).max(), 1.0))
    centre = (lo + hi) / 2
    ax.set_xlim(centre[0] - 0.55 * span[0], centre[0] + 0.55 * span[0])
    ax.set_ylim(centre[1] - 0.55 * span[1], centre[1] + 0.55 * span[1])
    ax.set_zlim(centre[2] - 0.55 * span[2], centre[2] + 0.55 * span[2])
    ax.set_box_aspect(span, zoom=0.85)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))


def plot_graph(run, out):
    a = run.agents
    s = len(a.times) - 1
    p, here, segments = formation_at(run, s)
    fig = plt.figure(figsize=FIG_SIZE_IN, dpi=FIG_DPI)
    ax = fig.add_subplot(projection="3d")
    fig.subplots_adjust(left=0.0, right=0.8, bottom=0.03, top=0.93)
    draw_formation(ax, p, here, a.leader, segments, 40)
    if here.sum() <= MAX_LABELLED_AGENTS:
        for k in np.flatnonzero(here):
            ax.text(p[k, 0], p[k, 1], p[k, 2], f" {a.keys[k]}", fontsize=8)
    equal_axes(ax, p[here] if here.any() else np.zeros((1, 3)))
    absent = [str(k) for k in a.keys[~here]]
    title = (f"Formation graph of {run.name} at t = {a.times[s]:g} s: {here.sum()} agents "
             f"({(a.leader & here).sum()} leaders), {len(segments)} edges")
    label_3d(ax, title + (f"; absent: {', '.join(absent)}" if absent else ""))
    legend_3d(ax)
    save(fig, os.path.join(out, "graph.png"))


def plot_all(run, out):
    """Every figure; returns {file: drawn as summary bands}."""
    a, e = run.agents, run.edges
    columns = ("vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz", "position_error")
    t, grids = decimate(a.times, [a.values[c] for c in columns])
    agent_grids = dict(zip(columns, grids))
    edge_t, edge_grids = decimate(e.times, [e.values["bearing_error"], e.values["attitude_error"]])
    plot_trajectories(run, out)
    banded = plot_error_figures(run, out, t, agent_grids, edge_t, edge_grids)
    banded.update(plot_state_figures(run, out, t, agent_grids))
    plot_graph(run, out)
    if run.actuators is not None:
        banded.update(plot_actuators(run, out))
    return banded


def largest_per_sample(grid):
    """The largest value of each row, NaN where the row has none."""
    present = ~np.all(np.isnan(grid), axis=1)
    out = np.full(grid.shape[0], np.nan)
    out[present] = np.nanmax(grid[present], axis=1)
    return out


def plot_compare(runs, labels, path):
    """Fig. 6a's largest bearing error of two runs side by side, on one scale (--compare)."""
    fig, axes = plt.subplots(1, 2, figsize=FIG_SIZE_IN, dpi=FIG_DPI, sharey=True, squeeze=False, layout="constrained")
    fig.suptitle(f"Largest bearing error over the edges: {labels[0]} | {labels[1]}")
    for ax, run, label in zip(axes[0], runs, labels):
        t, (grid,) = decimate(run.edges.times, [run.edges.values["bearing_error"]])
        t_range = (float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
        shade_phases(ax, run.summary["phases"], t_range, names=True)
        ax.set_yscale("log")
        ax.plot(t, np.maximum(largest_per_sample(grid), LOG_FLOOR), color=LEADER, lw=0.9, label="max over the edges")
        threshold_marks(run.summary["phases"], "bearing_error")(ax)
        ax.set_title(label, fontsize=9, pad=14)   # above the phases' names
        ax.set_xlabel("t [s]")
        ax.grid(True, which="major", lw=0.3, alpha=0.5)
    axes[0][0].set_ylabel(f"bearing error [-] (log, zeros at {LOG_FLOOR:g})")
    axes[0][0].legend(loc="lower left", fontsize=7)
    save(fig, path)


def section_compare(runs, labels):
    """--compare: each phase's result in both runs, and the largest error of each in flight."""
    if runs is None:
        return []
    def phase_row(name, phases):
        found = [p for p in phases if p.get("name", "final") == name]
        return found[0] if found else None
    rows = []
    names = [p["name"] for p in runs[0].summary["phases"]]
    names += [p["name"] for p in runs[1].summary["phases"] if p["name"] not in names]
    for name in names + ["final"]:
        cells = []
        for run in runs:
            p = run.summary["final"] if name == "final" else phase_row(name, run.summary["phases"])
            cells.append("—" if p is None else f"{num(p['max_bearing_error_end'])} ({result_of(p)})")
        rows.append([name] + cells)
    worst = []
    for run in runs:
        after = run.edges.times >= run.summary["phases"][0]["t_end"]
        w = largest_per_sample(run.edges.values["bearing_error"][after])
        worst.append(num(float(np.nanmax(w))) if np.isfinite(w).any() else "—")
    rows.append(["largest logged after the first phase"] + worst)
    return (["", f"## Compared: {labels[0]} and {labels[1]}", "",
             f"The max bearing error at each phase's end, and the largest logged once the first phase is over, "
             f"of this run ({labels[0]}) and of `{runs[1].folder}` ({labels[1]}).", ""]
            + table(["phase", labels[0], labels[1]], rows))


def plot_actuators(run, out):
    c, q = run.actuators, run.scenario["quadrotor"]
    columns = ("tilt", "thrust", "tau_x", "tau_y", "tau_z", "tau_demand_x", "tau_demand_y", "tau_demand_z")
    t, grids = decimate(c.times, [c.values[k] for k in columns])
    g = dict(zip(columns, grids))
    leader = np.isin(c.keys, run.agents.keys[run.agents.leader])
    labels = [f"agent {a} ({'leader' if l else 'follower'})" for a, l in zip(c.keys, leader)]
    series = Series(labels, [{"ls": "--" if l else "-"} for l in leader],
                    [("leaders", leader, LEADER), ("followers", ~leader, FOLLOWER)], MAX_LEGEND_AGENTS)
    limits = {"tilt [deg]": [math.degrees(q["tilt_max_rad"])], "thrust [N]": [q["thrust_min"], q["thrust_max"]],
              "max |τ_k| applied [N m]": [max(q["torque_max"])],
              "max |τ_k| asked [N m]": [max(q["torque_max"])]}

    def decorate(ax):
        for y in limits.get(ax.get_ylabel(), []):
            ax.axhline(y, color="k", ls="--", lw=0.9)
    applied = np.maximum.reduce([np.abs(g[k]) for k in ("tau_x", "tau_y", "tau_z")])
    demanded = np.maximum.reduce([np.abs(g[k]) for k in ("tau_demand_x", "tau_demand_y", "tau_demand_z")])
    panels = [(np.degrees(g["tilt"]), "tilt [deg]"), (g["thrust"], "thrust [N]"),
              (applied, "max |τ_k| applied [N m]"), (demanded, "max |τ_k| asked [N m]")]
    time_figure(os.path.join(out, ACTUATOR_FIGURE[0]), f"Actuators per agent, limits dashed — {run.name}{series.note('agents')}", t, panels,
                series, run.summary["phases"], decorate=decorate)
    return {ACTUATOR_FIGURE[0]: series.banded}


def phase_at(phases, t):
    for phase in phases:
        if phase["t_start"] <= t < phase["t_end"]:
            return phase["name"]
    return phases[-1]["name"] if phases else ""


def animate(run, path, frames=ANIMATION_FRAMES):
    """An animated GIF of the formation: a window of fixed size that follows its centroid, the
    graph's edges, and each agent's last few seconds of path."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    a = run.agents
    samples = np.unique(np.linspace(0, len(a.times) - 1, frames).round().astype(int))
    p = np.stack([a.values["px"], a.values["py"], -a.values["pz"]], axis=2)      # (S, K, 3), NaN = absent
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        centre = np.nanmean(p, axis=1)
        half = max(1.2 * float(np.nanmax(np.abs(p - centre[:, None, :]))), 0.5)
    step = float(np.median(np.diff(a.times))) if len(a.times) > 1 else 1.0
    trail = max(1, int(round(ANIMATION_TRAIL_S / step)))
    fig = plt.figure(figsize=ANIMATION_SIZE_IN, dpi=FIG_DPI)
    ax = fig.add_subplot(projection="3d")
    fig.subplots_adjust(left=0.0, right=0.95, bottom=0.05, top=0.92)

    def draw(n):
        s = samples[n]
        ax.cla()
        here_p, here, segments = formation_at(run, s)
        draw_formation(ax, here_p, here, a.leader, segments, 30)
        for k, leader in enumerate(a.leader):
            tail = p[max(0, s - trail):s + 1, k]
            ax.plot(tail[:, 0], tail[:, 1], tail[:, 2], lw=0.6, alpha=0.6, color=LEADER if leader else FOLLOWER)
        c = centre[s] if np.isfinite(centre[s]).all() else np.zeros(3)
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
        ax.set_zlim(c[2] - half, c[2] + half)
        label_3d(ax, f"{run.name}: t = {a.times[s]:.1f} s, {phase_at(run.summary['phases'], a.times[s])}")

    FuncAnimation(fig, draw, frames=len(samples)).save(path, writer=PillowWriter(fps=10))
    plt.close(fig)
    return len(samples)


# ----------------------------------------------------------------------------------- report

def num(value):
    """A summary.json number exactly: repr of the float it parses to; '—' for null."""
    return "—" if value is None else repr(float(value))


def inline(value):
    """A summary.json value on one line: lists in brackets, mappings as k: v, text on one line."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {inline(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(inline(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return " ".join(str(value).split())


def yes_no(flag):
    return {True: "yes", False: "no"}.get(flag, str(flag))


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |" for row in rows]


def truncated(rows, what):
    if len(rows) <= MAX_TABLE_ROWS:
        return rows, []
    return rows[:MAX_TABLE_ROWS], ["", f"(The first {MAX_TABLE_ROWS} of {len(rows)} {what}; the rest are in "
                                       "summary.json.)"]


def result_of(phase):
    return {True: "PASS", False: "FAIL", None: "not reached"}.get(phase["pass"], str(phase["pass"]))


def section_result(run):
    s = run.summary
    losses = "".join(f"; agent {l['agent']} missing from t = {num(l['t'])} s ({l['reason']}"
                     + (f", back at step {l['step_back']})" if l["step_back"] is not None else ")") for l in s["losses"])
    if s["outcome"] == "interrupted":
        verdict = f"**INTERRUPTED** at t = {num(s['t_end'])} s of {num(s['duration'])} s{losses}"
    elif s["outcome"] == "landed":
        verdict = f"**LANDED** at t = {num(s['t_end'])} s of {num(s['duration'])} s: a LAND command ended the run"
    elif s["outcome"] == "lost":
        verdict = f"**LOST**: an agent was missing from the run{losses}"
    elif s["pass"]:
        verdict = "**PASS**: every phase reached passed"
    else:
        failed = [p["name"] for p in s["phases"] + [dict(s["final"], name="final")] if p["pass"] is False]
        verdict = f"**FAIL**: {', '.join(failed) or 'see the table'}"
    rows = [[p["name"], num(p["t_start"]), num(p["t_end"]), num(p["max_bearing_error_end"]),
             num(p["threshold_bearing_error"]), num(p["max_attitude_error_end"]),
             num(p["threshold_attitude_error"]), result_of(p)] for p in s["phases"]]
    f = s["final"]
    rows.append(["final", num(f["t_start"]), num(f["t_end"]), num(f["max_bearing_error_end"]),
                 num(f["threshold_bearing_error"]), num(f["max_attitude_error_end"]),
                 num(f["threshold_attitude_error"]), result_of(f)])
    return [f"# Run report: {run.name} ({s['source']})", "", f"Result: {verdict}", "",
            "## Summary per phase", "",
            "Maxima over the edges at each phase's end, exactly as in summary.json.", ""] + table(
        ["phase", "t_start [s]", "t_end [s]", "max bearing error", "threshold", "max attitude error",
         "threshold", "result"], rows)


def section_run(run):
    s, a, e = run.summary, run.agents, run.edges
    log_hz = (len(a.times) - 1) / (a.times[-1] - a.times[0]) if len(a.times) > 1 else float("nan")
    rates = s["rates"]
    rows = [["source", s["source"]], ["control steps", s["run"]["control_steps"]],
            ["wall time [s]", num(s["run"]["wall_time_s"])], ["outcome", s["outcome"]],
            ["duration / t_end [s]", f"{num(s['duration'])} / {num(s['t_end'])}"],
            ["rates (summary.json) [Hz]", f"control {num(rates['control_hz'])}, integration "
                                          f"{num(rates['integration_hz'])}, log {num(rates['log_hz'])}"],
            ["samples in agents.csv", f"{len(a.times)} (t = {a.times[0]:g} … {a.times[-1]:g} s, "
                                      f"{log_hz:.6g} Hz from the sample times), {a.rows} rows"],
            ["samples in edges.csv", f"{len(e.times)}, {e.rows} rows"]]
    refused = {cause: n for cause, n in s["rejected"].items() if n}
    rows.append(["samples the monitor refused", ", ".join(f"{cause} {n}" for cause, n in refused.items()) or "none"])
    return ["", "## Run", ""] + table(["fact", "value"], rows)


GAIN_GLOSS = {"formation": "followers, law (22)", "attitude": "everyone, law (34)",
              "leader_position": "leaders' reference tracking", "leader_attitude": "leaders' tracking of Q_d"}
AGENT_SETTINGS = ("mass", "inertia", "initial")   # per agent in summary.json; shown once when shared


def vector(values):
    """A list of summary.json numbers, each exactly (num)."""
    return "[" + ", ".join(vector(v) if isinstance(v, list) else num(v) for v in values) + "]"


def position(values):
    """A position for people: 9 significant digits, -0 and rounding noise below 1e-9 shown as 0."""
    return "[" + ", ".join(f"{round(float(v), 9) + 0.0:.9g}" for v in values) + "]"


def degrees(rad):
    return f"{math.degrees(float(rad)):.12g}"


def named(values):
    """{"kp": 0.5, "kv": 2, "on": true} as 'kp 0.5, kv 2.0, on true' (every number exactly)."""
    return ", ".join(f"{k} {str(v).lower() if isinstance(v, bool) else num(v)}" for k, v in values.items())


def describe_initial(x0):
    parts = [f"within ±{num(x0['position_spread'])} m of its target" if x0["random_position"]
             else f"at {vector(x0['position'])} m"]
    if any(float(v) != 0.0 for v in x0["velocity"]):
        parts.append(f"velocity {vector(x0['velocity'])} m/s")
    q = x0["attitude"]
    if (q["qw"], q["qx"], q["qy"], q["qz"]) != (1, 0, 0, 0):
        parts.append(f"attitude (qw, qx, qy, qz) ({num(q['qw'])}, {num(q['qx'])}, {num(q['qy'])}, {num(q['qz'])})")
    if float(x0["attitude_spread_rad"]) > 0:
        parts.append(f"attitude spread up to {degrees(x0['attitude_spread_rad'])}°")
    if any(float(v) != 0.0 for v in x0["omega"]):
        parts.append(f"body rate {vector(x0['omega'])} rad/s")
    return "; ".join(parts)


SETTING_TEXT = {"mass": lambda a: f"{num(a['mass'])} kg", "inertia": lambda a: f"{vector(a['inertia'])} kg m²",
                "initial": lambda a: describe_initial(a["initial"])}


def describe_manoeuvre(m):
    over = f"over {num(m['duration'])} s from {num(m['t_start'])} s"
    if m["kind"] == "scale":
        return f"scale to {num(m['to'])} {over}"
    if m["kind"] == "altitude":
        sense = "down" if float(m["delta_z"]) > 0 else "up"
        return f"altitude Δz {num(m['delta_z'])} m ({sense}) {over}"
    return f"heading {degrees(m['delta_rad'])}° {over}"


def link_faults(link):
    """The link's faults in words: 'none' for the perfect link of the paper's reproduction."""
    parts = []
    if link["drop"] > 0:
        parts.append(f"{num(round(100 * link['drop'], 9))} % of samples lost, "
                     + (f"in bursts of {num(link['burst_length'])} on average" if link["burst_length"] > 0
                        else "independently"))
    if link["delay_periods"] > 0:
        parts.append(f"delayed {link['delay_periods']} control periods")
    return "; ".join(parts) if parts else "none (a perfect link)"


def sensors(n):
    """The resolved sensor: 'exact', or its models."""
    parts = []
    if n["bearing_sigma_rad"] > 0:
        parts.append(f"bearing σ {math.degrees(n['bearing_sigma_rad']):.3g}°")
    if n["field_of_view_rad"] < 2 * math.pi - 1e-12:
        parts.append(f"field of view {math.degrees(n['field_of_view_rad']):.3g}°")
    for key, label, unit in (("range_sigma", "range σ", " m"), ("velocity_sigma", "velocity σ", " m/s")):
        if n[key] > 0:
            parts.append(f"{label} {n[key]:g}{unit}")
    if n["attitude_sigma_rad"] > 0:
        parts.append(f"relative attitude σ {math.degrees(n['attitude_sigma_rad']):.3g}°")
    if n["period_steps"] > 1:
        parts.append(f"a capture every {n['period_steps']} control steps")
    if n["latency_periods"] > 0:
        parts.append(f"latency {n['latency_periods']} control steps")
    if n["dropout"] > 0:
        parts.append(f"{100 * n['dropout']:g} % of captures lost")
    if n["gyro_sigma_rad_s"] > 0 or n["gyro_bias_sigma_rad_s"] > 0:
        parts.append(f"gyro σ {math.degrees(n['gyro_sigma_rad_s']):.3g}°/s, bias σ {math.degrees(n['gyro_bias_sigma_rad_s']):.3g}°/s")
    return "; ".join(parts) if parts else "exact (the paper's)"


def section_scenario(run):
    """The scenario as it was resolved and flown: summary.json's resolved_scenario, defaults
    applied (scenario.yaml is never parsed; the appendix shows it as text)."""
    sc = run.scenario
    rates, schedule = sc["rates"], sc["schedule"]
    rows = [["description", inline(sc["description"]) or "—"], ["seed", sc["seed"]],
            ["duration [s]", num(sc["duration"])], ["dynamics", sc["dynamics"]],
            *([["quadrotor limits and attitude loop", inline(sc["quadrotor"])]] if sc["quadrotor"] else []),
            ["sensors", sensors(sc["sensor"])],
            ["rates [Hz]", f"control {num(rates['control_hz'])}, integration {num(rates['integration_hz'])}, "
                           f"log {num(rates['log_hz'])}"],
            ["link: max_age_periods", sc["link"]["max_age_periods"]],
            ["link: faults", link_faults(sc["link"])]]
    rows += [[f"link: from {e['from']} to {e['to']}", link_faults(e)] for e in sc["link"]["edges"]]
    rows += [[f"gains: {k} ({GAIN_GLOSS.get(k, '')})", named(v)] for k, v in sc["gains"].items()]
    rows += [["schedule: base_velocity [m/s]", vector(schedule["base_velocity"])],
             ["schedule: origin [m]", vector(schedule["origin"])],
             ["schedule: initial_scale", num(schedule["initial_scale"])],
             ["schedule: initial heading [°]", degrees(schedule["initial_heading_rad"])],
             ["schedule: path (SI units)", inline(schedule["path"]) if schedule["path"] else "none: the base velocity"],
             ["thresholds: final", named(sc["thresholds"]["final"])]]
    agents = sc["agents"]
    shared = {k for k in AGENT_SETTINGS if agents and all(a[k] == agents[0][k] for a in agents)}
    rows += [[f"every agent: {k}", SETTING_TEXT[k](agents[0])] for k in AGENT_SETTINGS if k in shared]
    lines = ["", f"## Scenario: {inline(sc['name'])}", "",
             "As loaded and flown, defaults applied (summary.json, resolved_scenario; the file's format: "
             "scenarios/README.md). The run's own duration and log rate can differ (bsw_simulate --duration, "
             "--log-hz): see Run.", ""] + table(["parameter", "value"], rows)
    phases = [[p["name"], num(p["t_start"]), num(p["t_end"]),
               "; ".join(describe_manoeuvre(m) for m in p["manoeuvres"]) or "—",
               f"max_bearing_error {num(p['max_bearing_error'])}, max_attitude_error {num(p['max_attitude_error'])}"]
              for p in schedule["phases"]]
    lines += ["", "Schedule phases (altitude: +z is down):", ""] + table(
        ["phase", "t_start [s]", "t_end [s]", "manoeuvres", "thresholds"], phases)
    rows = [[a["id"], a["role"], (position(a["target"]) if a["target"] is not None else "—")
             + (" (given)" if a["target_given"] is not None else ""),
             "; ".join(f"{k}: {SETTING_TEXT[k](a)}" for k in AGENT_SETTINGS if k not in shared) or "—"]
            for a in agents]
    shown, note = truncated(rows, "agents")
    return lines + ["", "Agents:", ""] + table(
        ["id", "role", "target at t = 0 [m]", "own settings"], shown) + note


def section_graph(run):
    s, c = run.summary, run.summary["checks"]
    g = s["graph"]
    edges = [[e["i"], e["j"], num(e["weight"]), inline([float(v) for v in e["g_F"]])] for e in g["edges"]]
    shown, note = truncated(edges, "edges")
    r, u, f, a = c["rigidity"], c["uniqueness"], c["feedforward"], c["attitude_sync"]
    checks = [
        ["rigidity", f"rigid: {yes_no(r['infinitesimally_rigid'])}, rank {r['rank']} of {r['expected_rank']} "
                     f"({r['method']})",
         "the desired bearings fix the shape up to translation and scale (infinitesimal bearing rigidity)"],
        ["uniqueness", f"unique: {yes_no(u['unique'])}, B_FF min pivot ratio {num(u['b_ff_min_pivot_ratio'])}",
         "the leaders determine one target for every follower (B_FF non-singular; a ratio near 0 is nearly singular)"],
        ["feed-forward", f"ν_min {num(f['nu_min'])}, lag τ {num(f['lag_s'])} s, limit {num(f['limit_s'])} s",
         "law (22)'s acceleration feed-forward loop is stable while its lag τ stays below k_v/k_p"],
        ["attitude sync", f"μ_min {num(a['mu_min'])}, slow rate {num(a['slow_rate'])} 1/s, λ_max "
                          f"{num(a['lambda_max'])}, zoh {num(a['zoh'])}",
         "(34) converges at the slow rate; overdamped while k_ω² μ_min ≥ 2 k_q; the held torque "
         "diverges when zoh = h k_ω λ_max reaches 2"],
    ]
    return (["", "## Graph", "", f"{s['agents']} agents, leaders {inline(g['leaders'])}, {len(g['edges'])} edges "
             "(desired bearings g\\*_F in the formation frame).", ""] + table(["i", "j", "weight", "g\\*_F"], shown)
            + note + ["", "Checks (summary.json):", ""] + table(["check", "result", "meaning"], checks))


def section_gaps(run):
    a, e = run.agents, run.edges
    found = gaps(a.times, a.present)
    lines = ["", "## Gaps", ""]
    if not found:
        lines.append(f"None: every agent has a row at every one of the {len(a.times)} sample times of agents.csv.")
    else:
        def t(s):
            return "—" if s is None else repr(float(a.times[s]))
        rows = [[a.keys[k], t(first), t(last), n, t(before), t(after)] for k, first, last, n, before, after in found]
        lines += [f"Sample times of agents.csv at which an agent has no row ({len(found)} gaps); "
                  "its lines break there in the figures.", ""]
        lines += table(["agent", "from t [s]", "to t [s]", "samples missing", "last seen [s]", "back at [s]"], rows)
    broken = sorted({e.pairs[k] for k, *_ in gaps(e.times, e.present)})
    if broken:
        lines += ["", f"Edges with missing samples in edges.csv: {', '.join(f'{i}–{j}' for i, j in broken)}."]
    return lines


def stretches(flags):
    """Lengths of the runs of True in a 1-D boolean array."""
    edges = np.diff(np.concatenate(([0], flags.astype(np.int8), [0])))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


def section_actuators(run):
    c = run.actuators
    if c is None:
        if run.scenario["dynamics"] != "quadrotor":
            return []
        return ["", "## Actuators", "", "Not logged: this run folder has no actuators.csv (a monitor started "
                "without the agents' actuators topic, or a folder written before it had one)."]
    q = run.scenario["quadrotor"]
    dt = float(np.median(np.diff(c.times))) if len(c.times) > 1 else 0.0
    sat = np.where(c.present, c.values["saturated"], 0).astype(np.int64)
    rows = []
    for k, agent in enumerate(c.keys):
        n = int(c.present[:, k].sum())
        share = [f"{100.0 * np.count_nonzero(sat[:, k] & bit) / max(n, 1):.2f} %" for bit in (1, 2, 4)]
        runs = stretches(sat[:, k] != 0)
        longest = f"{runs.max() * dt:.2f}" if runs.size else "0"
        tilt = np.nanmax(c.values["tilt"][:, k])
        thrust = c.values["thrust"][:, k]
        rows.append([agent, n, *share, runs.size, longest, f"{math.degrees(tilt):.2f}",
                     f"{np.nanmin(thrust):.3f} – {np.nanmax(thrust):.3f}"])
    lines = ["", "## Actuators", "",
             f"How often and how long the quadrotor's demands met its limits (actuators.csv, {len(c.times)} samples "
             f"{dt:g} s apart): tilt ≤ {math.degrees(q['tilt_max_rad']):g}°, thrust {q['thrust_min']:g} – "
             f"{q['thrust_max']:g} N, |τ_k| ≤ {inline(q['torque_max'])} N m, motor lag {q['motor_time_constant']:g} s. "
             "A sample counts as saturated when a limit changed its command: the acceleration cut (tilt limit or "
             "thrust range), the thrust clipped, a torque component clipped.", ""]
    lines += table(["agent", "samples", "acceleration cut", "thrust clipped", "torque clipped", "saturated stretches",
                    "longest [s]", "max tilt [deg]", "thrust applied [N]"], rows)
    return lines


def section_figures(banded, report_dir, figures_dir, figures, animation=None):
    lines = ["", "## Figures", "", f"Every figure is {FIG_PIXELS[0]}×{FIG_PIXELS[1]} pixels; time series "
             f"are drawn from at most {MAX_PLOT_SAMPLES} samples; log axes draw values below "
             f"{LOG_FLOOR:g} (exact zeros) at {LOG_FLOOR:g}."]
    for file, caption in figures:
        link = os.path.relpath(os.path.join(figures_dir, file), report_dir).replace(os.sep, "/")
        more = (" Drawn as summary bands (median, min–max band and max) for readability."
                if banded.get(file) else "")
        text = caption.replace("*", "\\*")
        lines += ["", f"![{text}]({link})", "", f"{text}.{more}"]
    if animation:
        link = os.path.relpath(animation, report_dir).replace(os.sep, "/")
        lines += ["", f"![The formation in motion]({link})", "",
                  "The formation in motion: a window that follows its centroid, the graph's edges, and "
                  f"each agent's last {ANIMATION_TRAIL_S:g} s of path."]
    return lines


def section_yaml(run):
    text = run.scenario_text.rstrip("\n").split("\n")
    note = ["", f"(The first {MAX_YAML_LINES} of {len(text)} lines.)"] if len(text) > MAX_YAML_LINES else []
    return ["", "## Appendix: scenario.yaml", "", "```yaml"] + text[:MAX_YAML_LINES] + ["```"] + note


def write_report(run, banded, report_path, figures_dir, animation=None, compared=None):
    report_dir = os.path.dirname(os.path.abspath(report_path))
    figures = figures_of(run) + (((COMPARE_FIGURE, compare_caption(compared[1])),) if compared else ())
    lines = (section_result(run) + section_run(run) + section_scenario(run) + section_graph(run)
             + section_gaps(run) + section_actuators(run) + section_compare(*(compared or (None, None)))
             + section_figures(banded, report_dir, figures_dir, figures, animation) + section_yaml(run))
    with open(report_path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


# ------------------------------------------------------------------------------------- main

def main(argv=None):
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="Exit status: 0 written, 2 malformed run folder, 3 missing Python module.")
    parser.add_argument("run_dir", metavar="RUN_DIR",
                        help="run folder (agents.csv, edges.csv, summary.json, scenario.yaml)")
    parser.add_argument("--out", metavar="DIR", help="write report.md and figures/ here (default: RUN_DIR)")
    parser.add_argument("--compare", metavar="OTHER_RUN",
                        help=f"also draw figures/{COMPARE_FIGURE}, this run's bearing error beside OTHER_RUN's, and "
                        "add a table of both runs' phases to the report")
    parser.add_argument("--labels", nargs=2, metavar=("THIS", "OTHER"),
                        help="the two runs' names in the comparison (default: their folders' names)")
    parser.add_argument("-q", "--quiet", action="store_true", help="only the last line, report: PATH")
    parser.add_argument("--animate", action="store_true",
                        help=f"also write figures/animation.gif ({ANIMATION_FRAMES} frames) and show it in the report")
    args = parser.parse_args(argv)
    say = (lambda *_: None) if args.quiet else (lambda text: print(f"report: {text}", flush=True))
    start = time.monotonic()
    try:
        if not os.path.isdir(args.run_dir):
            raise RunError(args.run_dir, "no such folder")
        run = Run(args.run_dir)
        other = None
        if args.compare:
            if not os.path.isdir(args.compare):
                raise RunError(args.compare, "no such folder")
            other = Run(args.compare)
    except RunError as e:
        print(f"report: error: {e}", file=sys.stderr)
        return 2
    say(f"read {run.agents.rows} agent rows and {run.edges.rows} edge rows of {run.name} "
        f"({time.monotonic() - start:.2f} s)")
    out = args.out or args.run_dir
    figures_dir = os.path.join(out, "figures")
    os.makedirs(figures_dir, exist_ok=True)
    banded = plot_all(run, figures_dir)
    compared = None
    if other is not None:
        labels = args.labels or [os.path.basename(os.path.normpath(d)) for d in (args.run_dir, args.compare)]
        plot_compare((run, other), labels, os.path.join(figures_dir, COMPARE_FIGURE))
        compared = ((run, other), labels)
    say(f"wrote {len(figures_of(run)) + (other is not None)} figures into {figures_dir} ({time.monotonic() - start:.2f} s)")
    animation = None
    if args.animate:
        animation = os.path.join(figures_dir, "animation.gif")
        frames = animate(run, animation)
        say(f"wrote {animation}, {frames} frames ({time.monotonic() - start:.2f} s)")
    report_path = os.path.join(out, "report.md")
    write_report(run, banded, report_path, figures_dir, animation, compared)
    print(f"report: {report_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
