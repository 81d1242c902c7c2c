"""Mission service under load: REST latency and WebSocket fan-out.

1. ``GET /api/v1/missions/{id}`` latency, p50 and p99, under C concurrent clients (default
   50, each on its own keep-alive connection, sending its requests back to back) polling a
   mission while it flies (2 stub vehicles at a 10 Hz slot rate); also one client alone,
   and the server's own mean handling time (from /metrics, all requests).
2. WebSocket fan-out: S subscribers (default 100) on one mission at a 10 Hz slot rate
   (slot period 1 s, time scale 10); counts each subscriber's missing slots (dropped
   messages), the server's own drop counter, and the spread of one slot's arrival times
   across the subscribers.

    python benchmarks/api_load.py
    python benchmarks/api_load.py --clients 50 --requests 40 --subscribers 100 --slots 100
    python benchmarks/api_load.py --client httpx   # the clients as one httpx pool, as before

The service runs as its own process (``swarm-isac serve``) with its stub vehicles; the load
generator is one asyncio process on the same machine, so on a small machine they share the
CPU and the figures describe the whole setup.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
from websockets.asyncio.client import connect

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

# the service launcher the tests use
from tests.api.live_service import ServiceProcess, wait_for_mission  # noqa: E402

TEN_HZ = {"slot_period_s": 1.0, "time_scale": 10.0}


class KeepAliveClient:
    """One client: one HTTP/1.1 keep-alive connection sending GETs, on asyncio streams.

    It spends about 0.1 ms of CPU per request, where an ``httpx.AsyncClient`` spends 1.5 to
    3.5 ms (a pool shared by C connections is scanned per request): on a small machine the
    load generator shares the CPU with the service, and httpx's own queueing was most of the
    latency it reported (``--client httpx`` still measures that way)."""

    def __init__(self, host: str, port: int, headers: dict[str, str]) -> None:
        self.host, self.port = host, port
        headers = {"Host": f"{host}:{port}", **headers}
        self.head = "".join(f"{name}: {value}\r\n" for name, value in headers.items())
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None

    async def __aenter__(self) -> KeepAliveClient:
        self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        return self

    async def __aexit__(self, *exc) -> None:
        self.writer.close()
        await self.writer.wait_closed()

    async def get(self, path: str) -> tuple[int, bytes]:
        """GET ``path``; the status and the body (the service always sends Content-Length)."""
        self.writer.write(f"GET {path} HTTP/1.1\r\n{self.head}\r\n".encode())
        head = (await self.reader.readuntil(b"\r\n\r\n")).decode("latin-1").split("\r\n")
        fields = dict(line.lower().split(": ", 1) for line in head[1:] if ": " in line)
        return int(head[0].split()[1]), await self.reader.readexactly(int(fields["content-length"]))


async def poll_latencies_s(
    service: ServiceProcess, mission_id: int, clients: int, requests: int, kind: str = "raw"
) -> tuple[np.ndarray, int]:
    """Each of ``clients`` clients sends ``requests`` GETs back to back; latencies and errors.
    ``kind`` raw: each client its own KeepAliveClient; httpx: one httpx.AsyncClient whose pool
    holds ``clients`` connections."""
    headers = {"Authorization": f"Bearer {service.token}"}
    if kind == "raw":

        async def own_client() -> tuple[list[float], int]:
            times, errors, path = [], 0, f"/api/v1/missions/{mission_id}"
            async with KeepAliveClient("127.0.0.1", service.port, headers) as client:
                await client.get(path)  # warm-up
                for _ in range(requests):
                    start = time.perf_counter()
                    status, _ = await client.get(path)
                    times.append(time.perf_counter() - start)
                    errors += status != 200
            return times, errors

        results = await asyncio.gather(*(own_client() for _ in range(clients)))
        return np.concatenate([r[0] for r in results]), sum(r[1] for r in results)
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(
        base_url=f"{service.base_url}/api/v1", headers=headers, limits=limits, timeout=30.0
    ) as client:

        async def one_client() -> tuple[list[float], int]:
            times, errors = [], 0
            await client.get(f"/missions/{mission_id}")  # warm-up: open the connection
            for _ in range(requests):
                start = time.perf_counter()
                response = await client.get(f"/missions/{mission_id}")
                times.append(time.perf_counter() - start)
                errors += response.status_code != 200
            return times, errors

        results = await asyncio.gather(*(one_client() for _ in range(clients)))
    return np.concatenate([r[0] for r in results]), sum(r[1] for r in results)


async def fan_out(service: ServiceProcess, mission_id: int, subscribers: int) -> list[dict]:
    """Every subscriber's received slots and arrival times, until the final message."""
    url = f"ws://127.0.0.1:{service.port}/api/v1/missions/{mission_id}/stream?token={service.token}"

    async def subscriber() -> dict:
        slots, arrivals, final = [], {}, None
        async with connect(url, open_timeout=30, max_queue=None) as ws:
            async for text in ws:
                message = json.loads(text)
                if message["type"] == "slot":
                    slots.append(message["record"]["slot"])
                    arrivals[message["record"]["slot"]] = time.perf_counter()
                elif message["final"]:
                    final = message
        return {"slots": slots, "arrivals": arrivals, "final": final}

    return await asyncio.gather(*(subscriber() for _ in range(subscribers)))


def metric(text: str, name: str, labels: str = "") -> float:
    key = f"{name}{{{labels}}} " if labels else f"{name} "
    line = next(line for line in text.splitlines() if line.startswith(key))
    return float(line.split()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--requests", type=int, default=40, help="per client")
    parser.add_argument("--subscribers", type=int, default=100)
    parser.add_argument("--slots", type=int, default=100, help="slots of the fan-out mission")
    parser.add_argument(
        "--client",
        choices=["raw", "httpx"],
        default="raw",
        help="the polling clients: raw (one light keep-alive connection each, "
        "the default) or httpx (one AsyncClient, a pool of C connections)",
    )
    args = parser.parse_args()
    load_before = os.getloadavg()[0]

    with tempfile.TemporaryDirectory() as tmp:
        service = ServiceProcess(Path(tmp) / "data", SWARM_ISAC_SHUTDOWN_TIMEOUT_S="5").start()
        try:
            with service.client() as client:
                polled = client.post(
                    "/missions",
                    json={
                        "policy": "hover-zf",
                        "vehicles": {"stub": 2},
                        "slots": 100000,
                        **TEN_HZ,
                    },
                ).json()
                wait_for_mission(client, polled["id"], lambda m: m["state"] == "tracking")
                alone, _ = asyncio.run(poll_latencies_s(service, polled["id"], 1, 200, args.client))
                latencies, errors = asyncio.run(
                    poll_latencies_s(
                        service, polled["id"], args.clients, args.requests, args.client
                    )
                )
                text, route = client.get("/metrics").text, 'route="/api/v1/missions/{mission_id}"'
                server_mean_ms = 1e3 * (
                    metric(text, "swarm_isac_http_request_duration_seconds_sum", route)
                    / metric(text, "swarm_isac_http_request_duration_seconds_count", route)
                )
                client.post(f"/missions/{polled['id']}/abort")
                wait_for_mission(client, polled["id"], lambda m: m["state"] == "aborted")

                fanned = client.post(
                    "/missions",
                    json={
                        "policy": "hover-zf",
                        "vehicles": {"stub": 2},
                        "slots": args.slots,
                        "link": "kinematic",
                        **TEN_HZ,
                    },
                ).json()
                received = asyncio.run(fan_out(service, fanned["id"], args.subscribers))
                summary = client.get(f"/missions/{fanned['id']}").json()["summary"]
                server_dropped = metric(
                    client.get("/metrics").text, "swarm_isac_stream_messages_dropped_total"
                )
        finally:
            service.stop()

    expected = list(range(1, args.slots + 1))
    missing = sum(len(set(expected) - set(r["slots"])) for r in received)
    out_of_order = sum(r["slots"] != sorted(r["slots"]) for r in received)
    spreads_ms = [
        1e3 * (max(t) - min(t))
        for t in ([r["arrivals"][s] for r in received if s in r["arrivals"]] for s in expected)
    ]
    report = {
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}",
        "load_average_1min_before": round(load_before, 2),
        "get_mission": {
            "clients": args.clients,
            "client": args.client,
            "requests": int(latencies.size),
            "errors": errors,
            "p50_ms": round(1e3 * float(np.percentile(latencies, 50)), 2),
            "p99_ms": round(1e3 * float(np.percentile(latencies, 99)), 2),
            "throughput_rps": round(latencies.size / latencies.sum() * args.clients, 1),
            "server_mean_ms": round(server_mean_ms, 2),
            "one_client_p50_ms": round(1e3 * float(np.percentile(alone, 50)), 2),
            "one_client_p99_ms": round(1e3 * float(np.percentile(alone, 99)), 2),
        },
        "websocket_fan_out": {
            "subscribers": args.subscribers,
            "slots": args.slots,
            "slot_rate_hz": 10,
            "mission_state": summary["state"],
            "missed_slots": summary["missed_slots"],
            "dropped_messages": missing,
            "server_dropped": int(server_dropped),
            "subscribers_out_of_order": out_of_order,
            "slot_arrival_spread_ms_p50": round(float(np.percentile(spreads_ms, 50)), 1),
            "slot_arrival_spread_ms_p99": round(float(np.percentile(spreads_ms, 99)), 1),
        },
    }
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
