"""Headless Chromium: an operator flies a mission from the dashboard's start form (two stub
vehicles, a target start and velocity of their own) and watches it through landing: the
form's refusals appear next to their fields, the map places the vehicles and the target at
the latitude and longitude the API reports (north up, a true scale bar, tiles from the
configured tile URL, here a loopback server), every vehicle's phase goes through tracking,
returning and landing to landed, and the CSV, report and flight-log buttons download what
the API serves (a kinematic mission's flight-log button is disabled). Needs
/usr/bin/chromium, as test_dashboard_browser.py.

``SWARM_ISAC_DASHBOARD_SCREENSHOT_RETURN=docs/dashboard-return.png`` keeps a screenshot taken
while the vehicles return."""

from __future__ import annotations

import math
import os
import shutil
import struct
import threading
import time
import zipfile
import zlib
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pymap3d
import pytest
from playwright.sync_api import sync_playwright

from api.report import METRICS
from tests.api.live_service import TOKEN, ServiceProcess, wait_for_mission
from tests.api.test_dashboard_browser import CHROMIUM, CHROMIUM_ARGS

pytestmark = pytest.mark.slow  # headless Chromium

SCREENSHOT_COPY = os.environ.get("SWARM_ISAC_DASHBOARD_SCREENSHOT_RETURN")
WAIT_MS = 120_000
TARGET_M, TARGET_MPS = [150.0, 60.0, 70.0], [-1.0, 0.5, 0.0]
FORM_BODY = {"vehicles": {"stub": 2}, "link": "mavlink", "slots": 20, "time_scale": 15}
# every phase each vehicle's table row shows, in order, recorded from the page's first frame
PHASE_LOG_JS = """
window.phaseLog = {};
setInterval(() => document.querySelectorAll('#vehicles tbody tr').forEach((row) => {
  const seen = (window.phaseLog[row.dataset.vehicle] ||= []);
  if (seen[seen.length - 1] !== row.dataset.phase) seen.push(row.dataset.phase);
}), 20);
"""
ANY_ROW_IN = "[...document.querySelectorAll('#vehicles tbody tr')].some(r => {})"


def transparent_png() -> bytes:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    header = struct.pack(">IIBBBBB", 1, 1, 8, 6, 0, 0, 0)  # 1 x 1, 8-bit RGBA
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(b"\0" * 5))
        + chunk(b"IEND", b"")
    )


class TileServer:
    """Slippy-map tiles on a loopback port; ``paths`` lists what was asked."""

    def __init__(self) -> None:
        self.paths: list[str] = []
        paths, tile = self.paths, transparent_png()

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 (the http.server name)
                paths.append(self.path)
                self.send_response(200)
                self.send_header("Content-Type", "image/png")
                self.send_header("Content-Length", str(len(tile)))
                self.end_headers()
                self.wfile.write(tile)

            def log_message(self, *args) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.template = f"http://127.0.0.1:{self.server.server_port}/tiles/{{z}}/{{x}}/{{y}}.png"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def tile_of(lat: float, lon: float, z: int) -> tuple[int, int]:
    """The Web Mercator tile (x, y) holding (lat, lon) at zoom z."""
    n, phi = 2**z, math.radians(lat)
    return int((lon + 180) / 360 * n), int((1 - math.asinh(math.tan(phi)) / math.pi) / 2 * n)


def markers(page, selector: str) -> list[dict]:
    return page.eval_on_selector_all(
        selector,
        "es => es.map(e => ({...e.dataset, cx: Number(e.getAttribute('cx') ?? "
        "Number(e.getAttribute('x')) + 5), cy: Number(e.getAttribute('cy') ?? "
        "Number(e.getAttribute('y')) + 5)}))",
    )


def fill_vector(page, prefix: str, values) -> None:
    for axis, value in zip(("x", "y", "z"), values, strict=True):
        page.fill(f"#start-target-{prefix}{axis}", str(value))


def field_error(page, field: str) -> str:
    return page.text_content(f"#start-form .field-error[data-field='{field}']")


@pytest.fixture
def tiles():
    server = TileServer()
    yield server
    server.close()


def test_an_operator_flies_a_mission_from_the_form(tmp_path, tiles):
    assert Path(CHROMIUM).exists(), f"{CHROMIUM} is missing: run `make test` (it installs it)"
    service = ServiceProcess(tmp_path / "data", SWARM_ISAC_MAP_TILE_URL=tiles.template).start()
    try:
        with service.client() as api, sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(
                    viewport={"width": 1400, "height": 1000}, accept_downloads=True
                )
                page.add_init_script(PHASE_LOG_JS)
                page.goto(f"{service.base_url}/#token={TOKEN}")
                page.wait_for_selector("#start-policy option[value='hover-zf']", state="attached")
                fly(page, api, tiles, tmp_path)
            finally:
                browser.close()
    finally:
        service.stop()


def fly(page, api, tiles, tmp_path) -> None:
    # refusals appear next to their field, in the service's words; nothing is launched
    page.fill("#start-connections", "udpout:nowhere")
    page.dispatch_event("#start-connections", "input")
    assert page.is_disabled("#start-vehicles")  # N is the strings' count
    page.click("#start-button")
    page.wait_for_function("document.querySelector(\"[data-field='vehicles']\").textContent")
    assert field_error(page, "vehicles").startswith("line 1: 'udpout:nowhere' is not a connection")
    page.fill("#start-connections", "")
    page.dispatch_event("#start-connections", "input")
    page.fill("#start-vehicles", "2")
    below_ground = [TARGET_M[0], TARGET_M[1], -5]
    fill_vector(page, "", below_ground)
    page.click("#start-button")
    page.wait_for_function("document.querySelector(\"[data-field='target-position']\").textContent")
    refusal = api.post(
        "/missions", json={**FORM_BODY, "config": {"target_start_position_m": below_ground}}
    )
    assert refusal.status_code == 422
    assert field_error(page, "target-position") == refusal.json()["detail"][0]["msg"]
    assert "below altitude_floor_m" in field_error(page, "target-position")
    assert field_error(page, "vehicles") == "" and page.text_content("#start-error") == ""
    assert page.get_attribute("#start-target-z", "aria-invalid") == "true"
    assert api.get("/missions").json()["total"] == 0

    # the default is named in the selector as well as under it
    pick = api.post(
        "/policies/default", json={**FORM_BODY, "config": {"target_start_position_m": TARGET_M}}
    ).json()
    fill_vector(page, "", TARGET_M)
    page.dispatch_event("#start-target-z", "change")
    page.wait_for_function(
        "document.querySelector('#start-policy option[value=\"\"]').textContent"
        f" == 'default ({pick['policy']})'"
    )

    # fly it
    fill_vector(page, "v", TARGET_MPS)
    page.fill("#start-slots", str(FORM_BODY["slots"]))
    page.fill("#start-time-scale", str(FORM_BODY["time_scale"]))
    page.click("#start-button")
    page.wait_for_selector("#missions tbody tr.selected", timeout=WAIT_MS)
    assert page.text_content("[data-field='target-position']") == ""
    mission_id = api.get("/missions").json()["items"][0]["id"]
    started = api.get(f"/missions/{mission_id}").json()
    assert started["policy"] == pick["policy"]
    assert started["system_config"]["target_start_position_m"] == TARGET_M
    assert started["system_config"]["target_start_velocity_mps"] == TARGET_MPS

    descending = "r.dataset.phase == 'landing' && Number(r.cells[7].textContent) < 45"  # height
    page.wait_for_function(ANY_ROW_IN.format(descending), timeout=WAIT_MS)
    assert page.text_content("#mission-state") == "returning"
    shot = tmp_path / "dashboard-return.png"
    page.screenshot(path=str(shot), full_page=True)
    if SCREENSHOT_COPY:
        shutil.copyfile(shot, SCREENSHOT_COPY)
    page.wait_for_function(
        "document.querySelector('#mission-state').textContent == 'completed' && "
        "[...document.querySelectorAll('#vehicles tbody tr')]"
        ".every(r => r.dataset.phase == 'landed')",
        timeout=WAIT_MS,
    )
    page.wait_for_selector("#summary tbody tr", timeout=WAIT_MS)  # the stream's final message
    # the state turns completed a moment before the summary is stored
    mission = wait_for_mission(api, mission_id, lambda m: m["summary"] is not None)
    assert mission["state"] == "completed"

    # each vehicle's phase, as the table showed it, went through the whole flight in order
    log = page.evaluate("window.phaseLog")
    assert sorted(log) == ["0", "1"], log
    for vehicle, seen in log.items():
        wanted = iter(seen)
        assert all(p in wanted for p in ("tracking", "returning", "landing", "landed")), (
            vehicle,
            seen,
        )
        assert seen[-1] == "landed", (vehicle, seen)
    check_map(page, mission, tiles)
    check_units(page, mission)
    check_downloads(page, api, mission_id, tmp_path)


def check_map(page, mission, tiles) -> None:
    """Markers at the API's lat/lon, north up, the scale bar true, tiles from the template."""
    bs_geodetic, bs_m = (
        mission["system_config"]["bs_geodetic"],
        mission["system_config"]["bs_position_m"],
    )
    uavs = {int(m["vehicle"]): m for m in markers(page, "#map circle.uav")}
    assert sorted(uavs) == [0, 1]
    for v in mission["vehicle_states"]:
        drawn = uavs[v["id"]]
        assert drawn["phase"] == "landed"
        assert float(drawn["lat"]) == pytest.approx(v["geodetic"][0], abs=1e-9)
        assert float(drawn["lon"]) == pytest.approx(v["geodetic"][1], abs=1e-9)
    (truth,) = markers(page, "#map circle.truth")
    target = mission["latest"]["targets"][0]
    assert float(truth["lat"]) == pytest.approx(target["truth_geodetic"][0], abs=1e-9)
    assert float(truth["lon"]) == pytest.approx(target["truth_geodetic"][1], abs=1e-9)
    east, north, up = (t - b for t, b in zip(target["truth"][:3], bs_m, strict=True))
    lat, lon, _ = pymap3d.enu2geodetic(east, north, up, *bs_geodetic)  # where it should be
    assert (float(truth["lat"]), float(truth["lon"])) == pytest.approx((lat, lon), abs=1e-6)
    assert 100 < east < 160 and 40 < north < 80  # near the form's target start, (150, 60)

    (bs,) = markers(page, "#map rect.bs")
    assert truth["cx"] > bs["cx"] and truth["cy"] < bs["cy"]  # east is right, north is up
    bar = page.eval_on_selector(
        "#map .scale-bar", "b => [Number(b.dataset.metres), Number(b.dataset.pixels)]"
    )
    metres_per_pixel = bar[0] / bar[1]
    drawn_px = math.hypot(truth["cx"] - bs["cx"], truth["cy"] - bs["cy"])
    assert drawn_px * metres_per_pixel == pytest.approx(math.hypot(east, north), rel=0.02)

    drawn = page.eval_on_selector_all(
        "#map image.tile",
        "ts => ts.map(t => [t.getAttribute('href'), "
        "Number(t.dataset.z), Number(t.dataset.x), Number(t.dataset.y)])",
    )
    assert drawn, "no tiles drawn with SWARM_ISAC_MAP_TILE_URL set"
    z = drawn[0][1]
    assert 15 <= z <= 19, drawn  # a few hundred metres of ground in 520 pixels
    for href, tz, tx, ty in drawn:
        assert href == tiles.template.format(z=tz, x=tx, y=ty)
    assert [z, *tile_of(*bs_geodetic[:2], z)] in [d[1:] for d in drawn]  # the BS's tile
    wanted = {href.split(str(tiles.server.server_port), 1)[1] for href, *_ in drawn}
    deadline = time.monotonic() + 30
    while not wanted <= set(tiles.paths) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert wanted <= set(tiles.paths), (wanted, tiles.paths)  # the browser fetched them


def check_units(page, mission) -> None:
    """One numbering (from 0), and every metric with its unit and meaning."""
    rows = page.eval_on_selector_all(
        "#vehicles tbody tr", "rs => rs.map(r => [...r.cells].map(c => c.textContent))"
    )
    heads = page.eval_on_selector_all("#vehicles thead th", "hs => hs.map(h => h.textContent)")
    assert heads[:2] == ["vehicle", "phase"] and "lat (deg)" in heads and "height (m)" in heads
    assert "battery (%, V)" in heads and "alt (m AMSL)" in heads
    assert [r[0] for r in rows] == ["0", "1"]
    for row, v in zip(rows, mission["vehicle_states"], strict=True):
        cell = dict(zip(heads, row, strict=True))
        assert cell["phase"] == "landed" and cell["armed"] == "no"
        assert cell["lat (deg)"] == f"{v['geodetic'][0]:.6f}"
        assert cell["battery (%, V)"].startswith(f"{v['battery_pct']:.0f} %")
    sinr = page.eval_on_selector_all(
        "#chart-sinr polyline.series", "ls => ls.map(l => l.dataset.series)"
    )
    assert sinr == ["UAV 0", "UAV 1"]
    caption = page.locator("figure:has(#chart-pcrb) figcaption")
    assert "trace(PCRB) per slot, m² + (m/s)²" in caption.text_content()
    assert "squared position error (m²) plus its squared velocity error" in caption.get_attribute(
        "title"
    )
    shown = page.eval_on_selector_all(
        "#summary tbody tr",
        "rs => rs.map(r => [r.dataset.metric, r.title, r.cells[2].textContent])",
    )
    assert {key for key, *_ in shown} == {k for k in METRICS if k in mission["summary"]}
    for key, meaning, unit in shown:
        assert (unit, meaning) == METRICS[key]


def check_downloads(page, api, mission_id: int, tmp_path: Path) -> None:
    """The CSV, report and flight-log buttons save what the API serves; a kinematic mission
    (no MAVLink) has no flight log, and its button says so by being disabled."""
    for button, name, path in (
        ("#csv-button", f"mission-{mission_id}.csv", "telemetry.csv"),
        ("#report-button", f"mission-{mission_id}-report.html", "report.html"),
        ("#tlog-button", f"mission-{mission_id}-tlogs.zip", "tlog"),
    ):
        with page.expect_download(timeout=WAIT_MS) as download:
            page.click(button)
        assert download.value.suggested_filename == name
        download.value.save_as(tmp_path / name)
        saved = (tmp_path / name).read_bytes()
        assert saved == api.get(f"/missions/{mission_id}/{path}").content
    csv_lines = (tmp_path / f"mission-{mission_id}.csv").read_text().splitlines()
    assert "uav0_lat_deg" in csv_lines[0].split(",") and len(csv_lines) == 1 + 20
    first = dict(zip(csv_lines[0].split(","), csv_lines[1].split(","), strict=True))
    assert abs(float(first["target_x_m"]) - TARGET_M[0]) < 5  # the form's target, a slot on
    assert "<h1>Mission" in (tmp_path / f"mission-{mission_id}-report.html").read_text()
    with zipfile.ZipFile(tmp_path / f"mission-{mission_id}-tlogs.zip") as archive:
        assert archive.namelist() == ["vehicle-0.tlog", "vehicle-1.tlog"]

    body = {"policy": "hover-zf", "vehicles": {"stub": 1}, "link": "kinematic", "slots": 2,
            "time_scale": 50}  # fmt: skip
    kinematic = api.post("/missions", json=body).json()["id"]
    wait_for_mission(api, kinematic, lambda m: m["state"] == "completed")
    page.wait_for_selector(f"#missions tbody tr[data-id='{kinematic}']", timeout=WAIT_MS)
    page.click(f"#missions tbody tr[data-id='{kinematic}']")
    page.wait_for_selector("#tlog-button[disabled]", state="attached", timeout=WAIT_MS)
