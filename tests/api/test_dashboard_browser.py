"""Headless Chromium opens the dashboard, enters the token, starts a mission (the random
policy, whose UAVs wander, on the two-targets scenario) and sees the UAV markers move on the
map, both targets' truth and estimate drawn and the trace(PCRB) chart grow, with a line per
target, the page asking nothing of any other host (no tile layer by default). The operator's
flight from the form is test_dashboard_operator.py. Needs /usr/bin/chromium (``make test``
installs it); without it this test fails, it does not skip."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from playwright.sync_api import sync_playwright

from tests.api.live_service import TOKEN, wait_for_mission

pytestmark = pytest.mark.slow  # headless Chromium

CHROMIUM = os.environ.get("SWARM_ISAC_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
SCREENSHOT_COPY = os.environ.get("SWARM_ISAC_DASHBOARD_SCREENSHOT")  # e.g. docs/dashboard.png
WAIT_MS = 120_000
POINTS_JS = "Number(document.querySelector('#chart-pcrb polyline.series')?.dataset.points)"


def uav_positions(page) -> list[tuple[float, float]]:
    return page.eval_on_selector_all(
        "#map circle.uav", "cs => cs.map(c => [Number(c.dataset.lat), Number(c.dataset.lon)])"
    )


def pcrb_points(page) -> int:
    return page.eval_on_selector_all(
        "#chart-pcrb polyline.series", "ls => ls.length ? Number(ls[0].dataset.points) : 0"
    )


def test_dashboard_shows_a_live_mission(service, tmp_path):
    assert Path(CHROMIUM).exists(), f"{CHROMIUM} is missing: run `make test` (it installs it)"
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            asked = []  # every URL the page requests: the service's own, nothing else
            page.on("request", lambda request: asked.append(request.url))
            page.goto(f"{service.base_url}/")
            page.wait_for_selector("#token-dialog[open]")
            page.fill("#token-input", TOKEN)
            page.click("#token-submit")
            page.wait_for_selector("#token-dialog", state="hidden")
            page.wait_for_selector("#start-policy option[value='random']", state="attached")

            # "default" is preselected and named, and renamed as the form changes
            assert page.input_value("#start-policy") == ""
            for scenario, n in (("paper", 2), ("two-targets", 4)):
                page.fill("#start-scenario", scenario)
                page.fill("#start-vehicles", str(n))
                page.dispatch_event("#start-vehicles", "change")
                with service.client() as api:
                    pick = api.post(
                        "/policies/default",
                        json={"scenario": scenario, "vehicles": {"stub": n}, "link": "mavlink"},
                    ).json()["policy"]
                page.wait_for_function(
                    f"document.querySelector('#start-default').textContent"
                    f".startsWith('default: {pick} (the best judged for N = {n} ')",
                    timeout=WAIT_MS,
                )

            page.select_option("#start-policy", "random")  # the hover baselines stay put
            page.fill("#start-scenario", "two-targets")
            page.fill("#start-vehicles", "2")
            page.fill("#start-slots", "1000")  # far more than the test waits: it aborts
            page.fill("#start-time-scale", "8")
            page.click("#start-button")
            page.wait_for_function(
                "document.querySelectorAll('#map circle.uav').length == 2", timeout=WAIT_MS
            )
            page.wait_for_function(f"{POINTS_JS} >= 3", timeout=WAIT_MS)
            first_positions, first_points = uav_positions(page), pcrb_points(page)
            page.wait_for_function(f"{POINTS_JS} >= {first_points + 20}", timeout=WAIT_MS)
            assert pcrb_points(page) > first_points
            later = uav_positions(page)
            assert len(later) == 2 and later != first_positions, (first_positions, later)
            assert page.text_content("#mission-state") == "tracking"
            for kind in ("truth", "estimate"):
                drawn = page.eval_on_selector_all(
                    f"#map .{kind}", "es => es.map(e => Number(e.dataset.target))"
                )
                assert sorted(drawn) == [0, 1], (kind, drawn)
            series = page.eval_on_selector_all(
                "#chart-pcrb polyline.series", "ls => ls.map(l => l.dataset.series)"
            )
            assert series == ["sum", "target 0", "target 1"], series
            sinr = page.eval_on_selector_all(
                "#chart-sinr polyline.series", "ls => ls.map(l => l.dataset.series)"
            )
            assert sinr == ["UAV 0", "UAV 1"], sinr  # numbered from 0, as the API and the CSV
            assert page.locator("#map image.tile").count() == 0  # no tile layer by default
            origin = service.base_url.replace("http", "ws", 1)
            assert asked and all(u.startswith((service.base_url, origin)) for u in asked), asked
            shot = tmp_path / "dashboard.png"
            page.screenshot(path=str(shot), full_page=True)
            if SCREENSHOT_COPY:
                shutil.copyfile(shot, SCREENSHOT_COPY)

            # the listing shows the mission; the abort control ends it
            assert page.locator("#missions tbody tr").count() == 1
            page.click("#abort-button")
            page.wait_for_function(
                "document.querySelector('#mission-state').textContent == 'aborted'", timeout=WAIT_MS
            )
        finally:
            browser.close()


def test_the_map_draws_the_confirmed_tracks_with_their_labels(service):
    """Tracker gm-phd (scenario intruders): the map and the side view draw the last slot's
    confirmed tracks, each its label and existence, and no slot estimates (a slot no track
    holds has a prior, not a target); truth only for the targets in the air. A seeded
    kinematic mission: which tracks its last slot holds is read from its records, since
    the last bits of a slot differ between CPUs."""
    body = {"policy": "search-zf", "scenario": "intruders", "vehicles": {"stub": 4},
            "link": "kinematic", "slots": 60, "time_scale": 1000, "seed": 0}  # fmt: skip
    with service.client() as api:
        mission_id = api.post("/missions", json=body).json()["id"]
        wait_for_mission(api, mission_id, lambda m: m["state"] == "completed")
        records = api.get(f"/missions/{mission_id}/telemetry", params={"limit": 1000}).json()
    last = records["items"][-1]
    assert len(records["items"]) == 60 and last["tracks"], last["tracks"]
    in_air = sum(t["in_air"] for t in last["targets"])
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.goto(f"{service.base_url}/")
            page.fill("#token-input", TOKEN)
            page.click("#token-submit")
            # the map is the last slot's once the stream has brought every slot (the slot
            # counter can say 60 / 60 before, from GET /missions/{id})
            page.wait_for_function(
                """want => {
                  const ts = [...document.querySelectorAll('#map path.track')];
                  return ts.length == want.length && ts.every((t, i) =>
                    Number(t.dataset.label) == want[i][0]
                    && Number(t.dataset.existence) == want[i][1]);
                }""",
                arg=[[t["label"], t["existence"]] for t in last["tracks"]],
                timeout=WAIT_MS,
            )
            labels = page.eval_on_selector_all(
                "#map text.track-label", "ts => ts.map(t => t.textContent)"
            )
            assert labels == [f"track {t['label']} ({t['existence']:.2f})" for t in last["tracks"]]
            assert page.locator("#map .estimate").count() == 0  # the slots' priors are not drawn
            assert page.locator("#map circle.truth").count() == in_air
            assert page.locator("#view-side path.track").count() == len(last["tracks"])
        finally:
            browser.close()
