"""Headless Chromium: the dashboard's Flight log button downloads the selected mission's
.tlog zip, and is disabled for a kinematic mission (no MAVLink). Needs /usr/bin/chromium
(``make test`` installs it), as test_dashboard_browser.py."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from playwright.sync_api import sync_playwright

from tests.api.live_service import TOKEN, watch
from tests.api.test_dashboard_browser import CHROMIUM, CHROMIUM_ARGS

pytestmark = pytest.mark.slow  # headless Chromium

WAIT_MS = 60_000


def test_the_flight_log_button_downloads_the_mission_s_logs(service, client, tmp_path):
    assert Path(CHROMIUM).exists(), f"{CHROMIUM} is missing: run `make test` (it installs it)"
    flown = client.post("/missions", json={"policy": "hover-zf", "vehicles": {"stub": 2},
                                           "slots": 5, "time_scale": 20}).json()["id"]  # fmt: skip
    assert watch(service, flown)[-1]["state"] == "completed"
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(accept_downloads=True)
            page.goto(f"{service.base_url}/#token={TOKEN}")
            page.wait_for_selector(f"#missions tbody tr[data-id='{flown}'].selected")
            page.wait_for_selector("#tlog-button:not([disabled])", timeout=WAIT_MS)
            with page.expect_download(timeout=WAIT_MS) as download:
                page.click("#tlog-button")
            assert download.value.suggested_filename == f"mission-{flown}-tlogs.zip"
            download.value.save_as(tmp_path / "logs.zip")
            with zipfile.ZipFile(tmp_path / "logs.zip") as archive:
                assert archive.namelist() == ["vehicle-0.tlog", "vehicle-1.tlog"]

            body = {"policy": "hover-zf", "vehicles": {"stub": 1}, "link": "kinematic",
                    "slots": 2, "time_scale": 50}  # fmt: skip
            kinematic = client.post("/missions", json=body).json()["id"]
            assert watch(service, kinematic)[-1]["state"] == "completed"
            page.wait_for_selector(f"#missions tbody tr[data-id='{kinematic}']", timeout=WAIT_MS)
            page.click(f"#missions tbody tr[data-id='{kinematic}']")
            page.wait_for_selector("#tlog-button[disabled]", state="attached", timeout=WAIT_MS)
        finally:
            browser.close()
