"""The one reader of the run-folder format (docs/run-folder.md), shared by scripts/report.py
and the tests (tests/py/).

A run folder is written by bsw_simulate and bsw_monitor (common/src/run_folder.cpp):
  agents.csv     header AGENT_COLUMNS, one row per agent per logged sample
  edges.csv      header EDGE_COLUMNS, one row per edge per logged sample
  actuators.csv  quadrotor runs only: header ACTUATOR_COLUMNS, one row per agent
                 per logged sample but the last (the command computed then, and the tilt)
  summary.json   FORMAT_VERSION: the resolved scenario, phases, final, checks, graph, run
                 (SUMMARY_LAYOUT: what is read)
  scenario.yaml  the scenario that ran, as text: kept for people, never parsed here (every number
                 a tool needs is in summary.json's resolved_scenario)

The column lists and the format version live here, once, for every Python tool. The C++ writer
spells the same headers in common/src/run_folder.cpp and its version in kRunFolderFormatVersion
(common/include/bsw/run_folder.hpp); tests/py/test_runfolder.py checks that a folder the writer
actually wrote has exactly these headers and this version, and that docs/run-folder.md documents them.

Run(folder) validates every row of both CSV files and the layout of summary.json, and reads
scenario.yaml as UTF-8 text; a malformed folder raises RunError, whose text is `FILE: PROBLEM`.
Needs numpy (Debian's python3-numpy; run with /usr/bin/python3), not PyYAML.
"""
import json
import math
import os

import numpy as np

FORMAT_VERSION = 9              # summary.json's format_version this reader reads
FILES = ("agents.csv", "edges.csv", "summary.json", "scenario.yaml")   # what a run folder holds

AGENT_COLUMNS = ("t", "agent", "role", "px", "py", "pz", "vx", "vy", "vz", "qw", "qx", "qy", "qz",
                 "wx", "wy", "wz", "position_error")
EDGE_COLUMNS = ("t", "i", "j", "bearing_error", "attitude_error")
ACTUATOR_COLUMNS = ("t", "agent", "ux", "uy", "uz", "ux_limited", "uy_limited", "uz_limited", "thrust_demand", "thrust",
                    "tau_demand_x", "tau_demand_y", "tau_demand_z", "tau_x", "tau_y", "tau_z", "tilt", "saturated")
# actuators.csv "saturated": a bit per limit that acted on the sample's command
SATURATION_BITS = {1: "acceleration (tilt limit or thrust range)", 2: "thrust clipped", 4: "torque clipped"}

NUMBER = "number"                   # a summary.json leaf that must be a number or null
PHASE_LAYOUT = {"t_start": NUMBER, "t_end": NUMBER, "max_bearing_error_end": NUMBER,
                "max_attitude_error_end": NUMBER, "edges_unjudged": None, "threshold_bearing_error": NUMBER,
                "threshold_attitude_error": NUMBER, "pass": None}
VECTOR = [NUMBER]                   # x, y, z
QUADROTOR_LAYOUT = {"thrust_min": NUMBER, "thrust_max": NUMBER, "tilt_max_rad": NUMBER, "body_rate_max_rad_s": NUMBER,
                    "torque_max": [NUMBER], "motor_time_constant": NUMBER, "k_att": NUMBER, "k_rate": NUMBER}
FORMATION_GAINS = {"kp": NUMBER, "kv": NUMBER, "accel_feedforward": NUMBER, "rotating_frame": None}
ATTITUDE_GAINS = {"kq": NUMBER, "kw": NUMBER, "accel_feedforward": NUMBER}
RESOLVED_LAYOUT = {   # the scenario as loaded, defaults applied; angles in radians
    "name": None, "description": None, "seed": None, "duration": NUMBER, "dynamics": None, "quadrotor": None,
    "sensor": {"bearing_sigma_rad": NUMBER, "field_of_view_rad": NUMBER, "range_sigma": NUMBER, "velocity_sigma": NUMBER,
               "attitude_sigma_rad": NUMBER, "period_steps": None, "latency_periods": None, "dropout": NUMBER,
               "gyro_sigma_rad_s": NUMBER, "gyro_bias_sigma_rad_s": NUMBER},
    "rates": {"control_hz": NUMBER, "integration_hz": NUMBER, "log_hz": NUMBER},
    "link": {"max_age_periods": None, "drop": NUMBER, "burst_length": NUMBER, "delay_periods": None,
             "edges": [{"from": None, "to": None, "drop": NUMBER, "burst_length": NUMBER, "delay_periods": None}]},
    "gains": {"formation": FORMATION_GAINS, "attitude": ATTITUDE_GAINS,
              "leader_position": FORMATION_GAINS, "leader_attitude": ATTITUDE_GAINS},
    "thresholds": {"final": {"max_bearing_error": NUMBER, "max_attitude_error": NUMBER}},
    "schedule": {"base_velocity": VECTOR, "base_velocity_frame": None, "origin": VECTOR, "initial_scale": NUMBER, "initial_heading_rad": NUMBER,
                 "path": None, "phases": [{"name": None, "t_start": NUMBER, "t_end": NUMBER, "max_bearing_error": NUMBER,
                             "max_attitude_error": NUMBER,
                             "manoeuvres": [{"kind": None, "t_start": NUMBER, "duration": NUMBER}]}]},
    "agents": [{"id": None, "role": None, "mass": NUMBER, "inertia": [VECTOR], "target": None, "target_given": None,
                "initial": {"random_position": None, "position_spread": NUMBER, "position": VECTOR,
                            "velocity": VECTOR, "attitude": {"qw": NUMBER, "qx": NUMBER, "qy": NUMBER, "qz": NUMBER},
                            "attitude_spread_rad": NUMBER, "omega": VECTOR}}]}
MANOEUVRE_VALUE = {"scale": "to", "altitude": "delta_z", "heading": "delta_rad"}   # kind: its parameter

# summary.json "rejected": the samples the judge refused, by cause (docs/dds.md, "Malformed samples")
REJECT_CAUSES = ("non_finite", "non_unit_quaternion", "wrong_sender", "step_outside_window", "stamp", "invalid_value")
SUMMARY_LAYOUT = {
    "scenario": None, "resolved_scenario": RESOLVED_LAYOUT, "source": None, "agents": None, "edges": None, "duration": NUMBER,
    "t_end": NUMBER, "rates": {"control_hz": NUMBER, "integration_hz": NUMBER, "log_hz": NUMBER},
    "phases": [dict(PHASE_LAYOUT, name=None)], "final": PHASE_LAYOUT,
    "checks": {"rigidity": {"infinitesimally_rigid": None, "rank": None, "expected_rank": None, "method": None},
               "uniqueness": {"unique": None, "b_ff_min_pivot_ratio": NUMBER},
               "feedforward": {"nu_min": NUMBER, "lag_s": NUMBER, "limit_s": NUMBER},
               "attitude_sync": {"mu_min": NUMBER, "slow_rate": NUMBER, "lambda_max": NUMBER, "zoh": NUMBER}},
    "graph": {"leaders": None, "edges": [{"i": None, "j": None, "weight": NUMBER, "g_F": None}]},
    "run": {"control_steps": None, "wall_time_s": NUMBER, "interrupted": None},
    "outcome": None, "losses": [{"agent": None, "step": None, "t": NUMBER, "reason": None, "step_back": None,
                                     "edges": None}],
    "rejected": {cause: None for cause in REJECT_CAUSES}, "pass": None}
OUTCOMES = ("completed", "landed", "lost", "interrupted")   # summary.json "outcome" (run policy)


class RunError(Exception):
    """A malformed run folder: which file, and what is wrong with it."""

    def __init__(self, path, problem):
        super().__init__(f"{path}: {problem}")


def read_text(path):
    if not os.path.isfile(path):
        raise RunError(path, "no such file")
    with open(path, "rb") as f:
        raw = f.read()
    if not raw or raw.isspace():
        raise RunError(path, "empty file")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise RunError(path, f"not UTF-8 text (byte {e.start})") from None


def field_of(rows, k, n):
    """Field k of every row of n fields, as text."""
    if k == n - 1:
        return [row.rpartition(",")[2] for row in rows]
    return [row.split(",", k + 1)[k] for row in rows]


def first_bad_number(path, rows, header, names):
    """The error for the first field of the named columns that is not a number."""
    columns = [(header.index(c), c) for c in names]
    for k, row in enumerate(rows):
        fields = row.split(",")
        for i, name in columns:
            try:
                float(fields[i])
            except ValueError:
                what = "empty field" if not fields[i].strip() else f"not a number: {fields[i]!r}"
                return RunError(path, f"line {k + 2}: column '{name}': {what}")
    return RunError(path, "unreadable numbers")


def check_finite(path, values, names, rows_of=None):
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        k, j = bad[0]
        what = "NaN" if np.isnan(values[k, j]) else "infinite value"
        line = (rows_of[k] if rows_of is not None else k) + 2
        raise RunError(path, f"line {line}: {what} in {names[j]}")


def read_csv(path, required, text_columns=(), optional_column=None):
    """Validates a CSV file: returns {column: array}, floats except text_columns (str arrays).
    optional_column may be empty: NaN then."""
    text = read_text(path)
    if not text.endswith("\n"):
        raise RunError(path, "does not end with a newline (truncated last line)")
    lines = text.split("\n")
    lines.pop()                                   # the empty string after the last newline
    header = lines[0].rstrip("\r").split(",")
    for column in required:
        if column not in header:
            raise RunError(path, f"missing column '{column}'")
    rows, n = lines[1:], len(header)
    if not rows:
        raise RunError(path, "no data rows (only the header)")
    counts = np.fromiter((row.count(",") for row in rows), dtype=np.int64, count=len(rows)) + 1
    bad = np.flatnonzero(counts != n)
    if bad.size:
        k = bad[0]
        problem = (("empty line" if not rows[k] else f"truncated: {counts[k]} of {n} fields")
                   if counts[k] < n else f"{counts[k]} fields, expected {n}")
        raise RunError(path, f"line {k + 2}: {problem}")
    numeric = sorted((c for c in required if c not in text_columns and c != optional_column), key=header.index)
    try:
        data = np.loadtxt(rows, delimiter=",", usecols=[header.index(c) for c in numeric],
                          comments=None, ndmin=2, dtype=np.float64)
    except ValueError:
        raise first_bad_number(path, rows, header, numeric) from None
    check_finite(path, data, numeric)
    table = {c: data[:, k] for k, c in enumerate(numeric)}
    for c in text_columns:
        table[c] = np.array(field_of(rows, header.index(c), n))
    if optional_column:
        texts = field_of(rows, header.index(optional_column), n)
        try:
            values = np.array([float(s) if s else math.nan for s in texts])
        except ValueError:
            raise first_bad_number(path, rows, header, [optional_column]) from None
        given = np.flatnonzero([bool(s) for s in texts])
        check_finite(path, values[given, None], [optional_column], rows_of=given)
        table[optional_column] = values
    return table


class Grid:
    """The rows of one CSV file on the grid of every sample time in it: times (S,), keys (K items),
    present (S, K) and values[column] (S, K), NaN where the item has no row at that time."""

    def __init__(self, path, table, keys, describe, columns):
        t = table["t"]
        if np.any(np.diff(t) < 0):
            k = np.flatnonzero(np.diff(t) < 0)[0] + 1
            raise RunError(path, f"line {k + 2}: time goes backwards (t = {t[k]!r} after {t[k - 1]!r})")
        self.times, sample = np.unique(t, return_inverse=True)
        self.keys, self.first_row, self.item = np.unique(keys, return_index=True, return_inverse=True)
        item = self.item
        flat = sample * len(self.keys) + item
        order = np.argsort(flat, kind="stable")
        repeated = np.flatnonzero(np.diff(flat[order]) == 0)
        if repeated.size:
            k = order[repeated[0] + 1]
            raise RunError(path, f"line {k + 2}: a second row for {describe(keys[k])} at t = {t[k]!r}")
        self.present = np.zeros((len(self.times), len(self.keys)), dtype=bool)
        self.present[sample, item] = True
        self.values = {}
        for column in columns:
            self.values[column] = np.full(self.present.shape, np.nan)
            self.values[column][sample, item] = table[column]
        self.rows = len(t)

    def at(self, t):
        """The index of sample time t (exactly, as written), or KeyError."""
        k = int(np.searchsorted(self.times, t))
        if k == len(self.times) or self.times[k] != t:
            raise KeyError(f"no sample at t = {t!r}")
        return k


def integral_ids(path, table, columns):
    for c in columns:
        bad = np.flatnonzero(table[c] != np.round(table[c]))
        if bad.size:
            raise RunError(path, f"line {bad[0] + 2}: {c} is not an integer id: {table[c][bad[0]]!r}")
    return [table[c].astype(np.int64) for c in columns]


def read_agents(path):
    table = read_csv(path, AGENT_COLUMNS, text_columns=("role",), optional_column="position_error")
    (ids,) = integral_ids(path, table, ("agent",))
    roles = table.pop("role")
    bad = np.flatnonzero((roles != "leader") & (roles != "follower"))
    if bad.size:
        raise RunError(path, f"line {bad[0] + 2}: role {roles[bad[0]]!r} is neither leader nor follower")
    grid = Grid(path, table, ids, lambda a: f"agent {a}", AGENT_COLUMNS[3:])
    grid.leader = roles[grid.first_row] == "leader"
    changed = np.flatnonzero(grid.leader[grid.item] != (roles == "leader"))
    if changed.size:
        k = changed[0]
        raise RunError(path, f"line {k + 2}: agent {ids[k]} changes role to {roles[k]}")
    return grid


def read_actuators(path):
    table = read_csv(path, ACTUATOR_COLUMNS)
    (ids,) = integral_ids(path, table, ("agent",))
    bad = np.flatnonzero((table["saturated"] != np.round(table["saturated"])) | (table["saturated"] < 0) |
                         (table["saturated"] > 7))
    if bad.size:
        raise RunError(path, f"line {bad[0] + 2}: saturated is not a set of the bits 1, 2, 4: {table['saturated'][bad[0]]!r}")
    return Grid(path, table, ids, lambda a: f"agent {a}", ACTUATOR_COLUMNS[2:])


def read_edges(path):
    table = read_csv(path, EDGE_COLUMNS)
    i, j = integral_ids(path, table, ("i", "j"))
    low = min(i.min(), j.min())
    span = int(max(i.max(), j.max()) - low) + 1

    def pair(key):
        return int(key // span + low), int(key % span + low)
    grid = Grid(path, table, (i - low) * span + (j - low), lambda key: "edge %d-%d" % pair(key), EDGE_COLUMNS[3:])
    grid.pairs = [pair(key) for key in grid.keys]
    return grid


def check_layout(path, value, layout, where=""):
    """Checks that summary.json has every key this tool reads, and numbers where it needs them."""
    if layout == NUMBER:
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise RunError(path, f"{where}: not a number: {value!r}")
    elif isinstance(layout, list):
        if not isinstance(value, list):
            raise RunError(path, f"{where}: not a list")
        for k, item in enumerate(value):
            check_layout(path, item, layout[0], f"{where}[{k}]")
    elif isinstance(layout, dict):
        if not isinstance(value, dict):
            raise RunError(path, f"{where or 'top level'}: not an object")
        for key, sub in layout.items():
            name = f"{where}.{key}" if where else key
            if key not in value:
                raise RunError(path, f"missing key '{name}'")
            check_layout(path, value[key], sub, name)


def read_summary(path):
    def no_constants(name):
        raise ValueError(f"{name} is not allowed")
    try:
        summary = json.loads(read_text(path), parse_constant=no_constants)
    except ValueError as e:
        raise RunError(path, f"not valid JSON: {e}") from None
    if not isinstance(summary, dict) or "format_version" not in summary:
        raise RunError(path, "missing key 'format_version'")
    if summary["format_version"] != FORMAT_VERSION:
        raise RunError(path, f"format_version {summary['format_version']!r}: this tool reads "
                       f"format_version {FORMAT_VERSION} (docs/run-folder.md)")
    check_layout(path, summary, SUMMARY_LAYOUT)
    for k, phase in enumerate(summary["resolved_scenario"]["schedule"]["phases"]):
        for m, manoeuvre in enumerate(phase["manoeuvres"]):
            where = f"resolved_scenario.schedule.phases[{k}].manoeuvres[{m}]"
            key = MANOEUVRE_VALUE.get(manoeuvre["kind"])
            if key is None:
                raise RunError(path, f"{where}.kind: unknown manoeuvre {manoeuvre['kind']!r}")
            if key not in manoeuvre:
                raise RunError(path, f"missing key '{where}.{key}'")
            check_layout(path, manoeuvre[key], NUMBER, f"{where}.{key}")
    quadrotor = summary["resolved_scenario"]["quadrotor"]
    if (quadrotor is None) != (summary["resolved_scenario"]["dynamics"] != "quadrotor"):
        raise RunError(path, "resolved_scenario.quadrotor: given exactly when dynamics is quadrotor")
    if quadrotor is not None:
        check_layout(path, quadrotor, QUADROTOR_LAYOUT, "resolved_scenario.quadrotor")
    return summary


class Run:
    """A validated run folder."""

    def __init__(self, folder):
        self.folder = folder
        self.summary = read_summary(os.path.join(folder, "summary.json"))
        self.scenario = self.summary["resolved_scenario"]
        self.scenario_text = read_text(os.path.join(folder, "scenario.yaml"))   # shown, never parsed
        self.agents = read_agents(os.path.join(folder, "agents.csv"))
        self.edges = read_edges(os.path.join(folder, "edges.csv"))
        actuators = os.path.join(folder, "actuators.csv")
        self.actuators = read_actuators(actuators) if os.path.exists(actuators) else None
        self.name = str(self.summary["scenario"])
        self.graph_pairs = [(int(e["i"]), int(e["j"])) for e in self.summary["graph"]["edges"]]
