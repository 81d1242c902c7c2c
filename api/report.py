"""A mission's exports: its telemetry as CSV (the columns of ``telemetry.csv``) and a report
in one self-contained HTML file (no script, no external resource: inline SVG plots and
CSS), to keep or mail after a flight.

The report holds the mission's request and final state, the summary with each metric's unit
and meaning, three plots (trace(PCRB) per slot; each UAV's communication SINR against
gamma_min; the plan view of the UAVs' and the targets' paths about the BS, ``plan_series``),
the vehicles as they ended, their departures, the state transitions, and the flight-log
links.
"""

from __future__ import annotations

import html
import io
import math
from collections.abc import Iterator, Sequence
from typing import Any

from api.store import MissionRow, Store
from swarm_isac.mission.telemetry import mission_csv

PAGE = 1000  # slot records read per query
COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")

# summary key -> (unit, meaning): the report's table, and the dashboard's tooltips say the same
METRICS: dict[str, tuple[str, str]] = {
    "mean_pcrb_trace": (
        "m² + (m/s)²",
        "mean over slots of trace(PCRB): the bound on the tracker's squared position error (m²) "
        "plus its squared velocity error ((m/s)²); lower is better",
    ),
    "violation_rate": ("share", "UAV-slots whose communication SINR fell under gamma_min"),
    "tracking_error_m_mean": ("m", "mean distance of each UAV from the waypoint it was sent"),
    "tracking_error_m_p95": ("m", "95th percentile of that distance"),
    "closest_target_approach_m": ("m", "closest any UAV came to any target in the air"),
    "mean_gospa": (
        "m",
        "mean over slots of GOSPA (alpha 2, cut-off gospa_cutoff_m, p 2): the track error that "
        "also counts missed and false targets; lower is better",
    ),
    "false_tracks_per_slot": ("count", "mean number of tracks matching no target, per slot"),
    "label_switches": (
        "count",
        "times a target's track (the one GOSPA assigns it) changed label; lower is better",
    ),
    "min_target_standoff_m": ("m", "the distance the safety filter keeps from the targets"),
    "closest_no_fly_zone_m": ("m", "least clearance of any UAV from any no-fly zone"),
    "safety_interventions": ("count", "waypoints the safety filter changed"),
    "missed_slots": ("count", "slots whose commands went out after the slot's deadline"),
    "slot_latency_ms_p50": ("ms", "median time from a slot's end to the next slot's commands"),
    "slot_latency_ms_p99": ("ms", "99th percentile of that time"),
    "plan_ahead": ("", "whether each slot was planned before the one before it ended"),
    "plan_ms_p50": ("ms", "median planning time ahead of a slot's end (plan_ahead)"),
    "plan_ms_p99": ("ms", "99th percentile of that time"),
    "plan_ahead_error_m_rms": (
        "m",
        "RMS distance of the vehicles at a slot's end from where the plan made ahead had them",
    ),
    "slots_flown": ("count", "tracking slots flown"),
    "all_vehicles_landed": ("", "after the return, whether every vehicle landed and disarmed"),
}


def stored_records(store: Store, mission_id: int) -> Iterator[dict[str, Any]]:
    """Every stored slot record of the mission, in slot order, a page at a time."""
    after = 0
    while page := store.telemetry(mission_id, after, PAGE):
        yield from page
        after = page[-1]["slot"]


def csv_text(records: list[dict[str, Any]]) -> str:
    """The records as ``telemetry.csv`` has them."""
    out = io.StringIO()
    mission_csv(records, out)
    return out.getvalue()


def _esc(value: Any) -> str:
    return html.escape("-" if value is None else str(value))


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return _esc(value)


def _table(rows: Sequence[Sequence[Any]], head: Sequence[str]) -> str:
    th = "".join(f"<th>{_esc(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


def svg_plot(
    series: Sequence[tuple[str, Sequence[float | None], Sequence[float | None]]],
    x_label: str,
    y_label: str,
    hline: float | None = None,
    equal_axes: bool = False,
    points: Sequence[tuple[str, float, float]] = (),
) -> str:
    """Lines (name, xs, ys) on one set of axes, as inline SVG, 560 x 320 px; None values
    break a line. ``hline``: a dashed threshold; ``equal_axes``: one metre is as long on
    both axes (a plan view); ``points``: labelled markers (name, x, y)."""
    width, height, pad = 560.0, 320.0, 48.0
    xs = [x for _, sx, sy in series for x, y in zip(sx, sy, strict=True) if _ok(x, y)]
    ys = [y for _, sx, sy in series for x, y in zip(sx, sy, strict=True) if _ok(x, y)]
    xs += [p[1] for p in points]
    ys += [p[2] for p in points] + ([hline] if hline is not None else [])
    if not xs:
        return "<p>no data</p>"
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    x1, y1 = (x1 if x1 > x0 else x0 + 1.0), (y1 if y1 > y0 else y0 + 1.0)
    sx, sy = (width - 2 * pad) / (x1 - x0), (height - 2 * pad) / (y1 - y0)
    if equal_axes:
        sx = sy = min(sx, sy)

    def px(x: float, y: float) -> str:
        return f"{pad + (x - x0) * sx:.1f},{height - pad - (y - y0) * sy:.1f}"

    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
        f'viewBox="0 0 {width:.0f} {height:.0f}" role="img">',
        f'<rect x="{pad}" y="{pad}" width="{width - 2 * pad}" height="{height - 2 * pad}" '
        'fill="none" stroke="#999"/>',
        f'<text x="{width / 2}" y="{height - 8}" text-anchor="middle">{_esc(x_label)}</text>',
        f'<text x="14" y="{height / 2}" text-anchor="middle" '
        f'transform="rotate(-90 14 {height / 2})">{_esc(y_label)}</text>',
        f'<text x="{pad}" y="{height - pad + 16}">{x0:.4g}</text>',
        f'<text x="{width - pad}" y="{height - pad + 16}" text-anchor="end">{x1:.4g}</text>',
        f'<text x="{pad - 4}" y="{height - pad}" text-anchor="end">{y0:.4g}</text>',
        f'<text x="{pad - 4}" y="{pad + 10}" text-anchor="end">{y1:.4g}</text>',
    ]
    if hline is not None:
        a, b = px(x0, hline), px(x1, hline)
        dashed = 'stroke="#555" stroke-dasharray="6 4" fill="none"'
        parts.append(f'<polyline points="{a} {b}" {dashed}/>')
    for k, (name, xs_k, ys_k) in enumerate(series):
        colour = COLOURS[k % len(COLOURS)]
        for run in _runs(xs_k, ys_k):
            line = " ".join(px(x, y) for x, y in run)
            parts.append(f'<polyline points="{line}" stroke="{colour}" fill="none"/>')
        parts.append(
            f'<text x="{width - pad + 4}" y="{pad + 14 * (k + 1)}" fill="{colour}" '
            f'font-size="11">{_esc(name)}</text>'
        )
    for name, x, y in points:
        cx, cy = px(x, y).split(",")
        parts.append(f'<rect x="{float(cx) - 4}" y="{float(cy) - 4}" width="8" height="8"/>')
        parts.append(f'<text x="{float(cx) + 6}" y="{float(cy) - 6}">{_esc(name)}</text>')
    return "".join(parts) + "</svg>"


def _ok(x: Any, y: Any) -> bool:
    return all(isinstance(v, int | float) and math.isfinite(v) for v in (x, y))


def _runs(xs: Sequence[Any], ys: Sequence[Any]) -> Iterator[list[tuple[float, float]]]:
    """The stretches of (x, y) without a missing value."""
    run: list[tuple[float, float]] = []
    for x, y in zip(xs, ys, strict=True):
        if _ok(x, y):
            run.append((x, y))
        elif run:
            yield run
            run = []
    if run:
        yield run


def plan_series(records: list[dict[str, Any]]) -> list[tuple[str, list, list]]:
    """The plan view's lines (name, east m, north m), one point per slot, None where there is
    none: each UAV; each target's truth while it is in the air; and each target's estimate,
    or with tracker gm-phd (records with ``tracks``), whose target slots hold priors until a
    track takes them, each confirmed track by its label over the slots that held it."""
    n = len(records[0]["uav_positions"])
    lines = [
        (f"UAV {i}", [r["uav_positions"][i][0] for r in records],
         [r["uav_positions"][i][1] for r in records])
        for i in range(n)
    ]  # fmt: skip

    def line(name: str, points: list) -> None:
        lines.append((name, [p and p[0] for p in points], [p and p[1] for p in points]))

    gmphd = isinstance(records[-1].get("tracks"), list)
    for k in range(len(records[0]["targets"])):
        slot_k = [r["targets"][k] for r in records]
        line(f"target {k} truth", [t["truth"] if t.get("in_air", True) else None for t in slot_k])
        if not gmphd:
            line(f"target {k} estimate", [t["estimate"] for t in slot_k])
    if gmphd:
        held = [{t["label"]: t["state"] for t in r.get("tracks") or []} for r in records]
        for label in sorted({label for slot in held for label in slot}):
            line(f"track {label}", [slot.get(label) for slot in held])
    return lines


def _plots(records: list[dict[str, Any]], system: dict[str, Any]) -> str:
    if not records:
        return "<p>No slot was flown.</p>"
    slots = [r["slot"] for r in records]
    n = len(records[0]["sinr_comm_db"])
    trace = svg_plot([("trace(PCRB)", slots, [r["pcrb_trace"] for r in records])], "slot",
                     "trace(PCRB), m² + (m/s)²")  # fmt: skip
    sinr = svg_plot(
        [(f"UAV {i}", slots, [r["sinr_comm_db"][i] for r in records]) for i in range(n)],
        "slot",
        "communication SINR, dB",
        hline=system.get("gamma_min_db"),
    )
    bs = system.get("bs_position_m") or [0.0, 0.0, 0.0]
    plan = svg_plot(plan_series(records), "east, m", "north, m", equal_axes=True,
                    points=[("BS", bs[0], bs[1])])  # fmt: skip
    return (
        f"<h2>Tracking quality</h2>{trace}<h2>Communication</h2>"
        "<p>Dashed: gamma_min, the SINR every UAV must keep.</p>"
        f"{sinr}<h2>Plan view (mission frame, north up)</h2>{plan}"
    )


def report_html(
    row: MissionRow,
    transitions: list[dict[str, Any]],
    records: list[dict[str, Any]],
    vehicles: list[dict[str, Any]],
    tlog_vehicles: Sequence[int],
) -> str:
    """The whole report of mission ``row``: one HTML document, nothing outside it."""
    request, summary = row.request, row.summary or {}
    head = [
        ("state", _esc(row.state)), ("reason", _esc(row.reason)),
        ("policy", _esc(request.get("policy"))), ("scenario", _esc(request.get("scenario"))),
        ("link", _esc(request.get("link"))), ("vehicles", _esc(len(vehicles))),
        ("slots", f"{_esc(row.slot)} of {_esc(request.get('slots'))}"),
        ("created", _esc(row.created_at)), ("last update", _esc(row.updated_at)),
    ]  # fmt: skip
    metrics = [
        (_esc(key), _fmt(summary.get(key)), _esc(unit), _esc(meaning))
        for key, (unit, meaning) in METRICS.items()
        if key in summary
    ]
    fleet = [
        (
            _esc(v["id"]), _esc(v.get("connection")), _esc(v.get("phase")), _esc(v.get("mode")),
            _esc(v.get("armed")), _geodetic(v.get("geodetic")), _fmt(v.get("height_m")),
            _fmt(v.get("battery_pct")), _esc(v.get("left_mission")),
        )
        for v in vehicles
    ]  # fmt: skip
    departures = [
        (_esc(d["vehicle"]), _esc(d["slot"]), _esc(d["phase"]), _esc(d["cause"]), _esc(d["reason"]))
        for d in summary.get("out_of_mission", [])
    ]
    steps = [(_esc(t["at"]), _esc(t["state"]), _esc(t["reason"])) for t in transitions]
    fleet_head = ["id", "connection", "phase", "mode", "armed", "lat, lon, alt (m)",
                  "height above take-off, m", "battery, %", "left the mission"]  # fmt: skip
    departed = ["vehicle", "slot", "phase", "cause", "reason"]
    departures_html = _table(departures, departed) if departures else "<p>None.</p>"
    base = f"/api/v1/missions/{row.id}"
    logs = "".join(
        f'<li><a href="{base}/tlog?vehicle={i}">vehicle {i}</a></li>' for i in tlog_vehicles
    )
    logs_html = (
        f"<ul>{logs}</ul><p>All in one zip: <a href='{base}/tlog'>{base}/tlog</a>. They need the "
        "API token: <code>curl -OJ -H 'Authorization: Bearer TOKEN' URL</code>.</p>"
        if tlog_vehicles
        else "<p>This mission has no flight log.</p>"
    )
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>swarm-isac mission {row.id} report</title>
<style>
body {{ font: 14px/1.4 system-ui, sans-serif; margin: 2em; max-width: 1100px; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; }}
th, td {{ border: 1px solid #ccc; padding: 3px 8px; text-align: left; vertical-align: top; }}
th {{ background: #f2f2f2; }} svg {{ font: 11px sans-serif; }}
</style></head><body>
<h1>Mission {row.id}</h1>
{_table(head, ["", ""])}
<h2>Summary</h2>
{_table(metrics, ["metric", "value", "unit", "meaning"])}
{_plots(records, row.system_config or {})}
<h2>Vehicles, as the mission ended</h2>
{_table(fleet, fleet_head)}
<h2>Departures</h2>
{departures_html}
<h2>States</h2>
{_table(steps, ["at (UTC)", "state", "reason"])}
<h2>Flight logs</h2>
{logs_html}
</body></html>
"""


def _geodetic(value: Sequence[float] | None) -> str:
    if not value:
        return "-"
    lat, lon, alt = value
    return f"{lat:.7f}, {lon:.7f}, {alt:.1f}"
