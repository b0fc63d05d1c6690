"""f2c dashboard: the feed (no ROS), the web server's page, script and stream read by a client, and the real
command on a live lockstep graph (inside scripts/netns.sh like every rclpy test)."""
from __future__ import annotations

import asyncio
import json
import os
import re
import subprocess
import sys
import time
import urllib.request

import numpy as np
from aiohttp.test_utils import TestClient, TestServer

from f2c_ros.dashboard.feed import DashboardFeed
from f2c_ros.dashboard.server import make_app

from .test_view_checks_graph import STEPS, _scenario, launch, models  # noqa: F401  (models: the fixture)

VIEWS = ["angles", "lidar"]


def _fill(feed: DashboardFeed, start: int, n: int) -> None:
    for k in range(start, start + n):
        t = k * 20_000_000
        feed.on_belief(t, 0, [True, k % 2 == 0], np.full(4, 0.5 + k))
        feed.on_information(t, VIEWS, [0.1 * k, 0.0 if k % 2 else 0.2])
        feed.on_reward(t, float(k), False)


def test_feed_events_and_snapshot():
    feed = DashboardFeed(VIEWS, history=10)
    feed.on_information(0, VIEWS, [1.0, 2.0])          # information may come before its belief
    _fill(feed, 0, 3)
    feed.on_diagnostics([("lidar", "ERROR", {"rejected": "3", "late_refiltered": "1", "inconsistent_ticks": "7",
                                             "missing_ticks": "2"}), ("other", "OK", {})])
    snap = feed.snapshot()
    ticks = [e for e in snap["events"] if e["kind"] == "tick"]
    assert [e["t"] for e in ticks] == [0.0, 0.02, 0.04]
    assert ticks[0]["info"] == [1.0, 2.0] and ticks[1]["fused"] == [True, False] and ticks[2]["var"] == 2.5
    assert snap["status"]["lidar"] == {"level": "ERROR", "rejected": 3, "late_refiltered": 1,
                                       "inconsistent_ticks": 7, "missing_ticks": 2}
    assert snap["status"]["angles"]["level"] == "none" and snap["counts"]["beliefs"] == 3
    seqs = [e["seq"] for e in snap["events"]]
    assert seqs == sorted(seqs) and snap["seq"] == seqs[-1]
    assert [e["seq"] for e in feed.events_since(seqs[-3])] == seqs[-2:]
    _fill(feed, 3, 20)                                  # history 10 ticks: 30 events kept
    assert len(feed.snapshot()["events"]) == 30


def test_server_page_script_snapshot_and_stream():
    feed = DashboardFeed(VIEWS)
    _fill(feed, 0, 5)

    async def run() -> None:
        client = TestClient(TestServer(make_app(feed, "bipedal", period_s=0.05)))
        await client.start_server()
        try:
            page = await client.get("/")
            text = await page.text()
            assert page.status == 200 and '<script src="/plotly.min.js">' in text and "bipedal" in text
            js = await client.get("/plotly.min.js")
            body = await js.read()
            assert js.status == 200 and len(body) > 1_000_000 and b"plotly" in body[:2000].lower()
            snap = await (await client.get("/api/snapshot")).json()
            assert snap["views"] == VIEWS and snap["counts"]["beliefs"] == 5
            last = snap["seq"]
            # the stream from the snapshot's last event: only what is new, as the page consumes it
            resp = await client.get(f"/api/stream?since={last}")
            assert resp.status == 200 and resp.headers["Content-Type"].startswith("text/event-stream")
            _fill(feed, 5, 2)
            got = []
            while len(got) < 6:
                line = (await asyncio.wait_for(resp.content.readline(), 5)).decode()
                if line.startswith("data: "):
                    got.append(json.loads(line[6:]))
            assert [e["seq"] for e in got] == list(range(last + 1, last + 7))
            assert [e["kind"] for e in got] == ["tick", "info", "return"] * 2 and got[3]["t"] == 0.12
            resp.close()
            assert (await client.get("/api/stream?since=x")).status == 400
        finally:
            await client.close()

    asyncio.run(run())


def test_dashboard_command_on_a_live_graph(models, tmp_path):  # noqa: F811  (the fixture)
    """``f2c dashboard`` beside a lockstep graph with view information on: its snapshot holds every belief tick,
    the information of the fused views, the returns and the belief node's per-view diagnostics."""
    from .ros_helpers import require_private_netns

    require_private_netns()
    scen = _scenario(tmp_path, view_information=True, diagnostics_hz=20.0)
    port = _free_port()
    dash = subprocess.Popen([sys.executable, "-m", "f2c_ros.cli", "dashboard", str(scen), "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=os.environ.copy())
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))    # loopback: never a proxy
    try:
        line = dash.stdout.readline()
        assert re.match(rf"f2c dashboard: http://127\.0\.0\.1:{port}/", line), line
        time.sleep(3.0)                                 # its subscriptions are matched before the graph starts
        launch(models, tmp_path, scen, "--pattern", "fixed:lidar")
        time.sleep(1.0)
        snap = json.load(opener.open(f"http://127.0.0.1:{port}/api/snapshot", timeout=10))
        page = opener.open(f"http://127.0.0.1:{port}/", timeout=10).read().decode()
    finally:
        dash.send_signal(subprocess.signal.SIGINT)
        out = dash.communicate(timeout=20)[0]
    assert "Plotly.newPlot" in page
    names = snap["views"]
    lidar = names.index("lidar")
    ticks = [e for e in snap["events"] if e["kind"] == "tick"]
    assert len(ticks) == STEPS + 1, (len(ticks), out)
    assert all(not e["fused"][lidar] and sum(e["fused"]) == 4 for e in ticks)
    info = [e for e in snap["events"] if e["kind"] == "info"]
    assert sorted(e["t"] for e in info) == [e["t"] for e in ticks]
    assert all(len(e["info"]) == 5 and e["info"][lidar] == 0.0 and sum(e["info"]) > 0 for e in info)
    returns = [e for e in snap["events"] if e["kind"] == "return"]
    assert len(returns) >= STEPS and returns[-1]["done"]
    # the belief node's per-view health as it ran (the graph is stopped by now: its views may read STALE)
    statuses = [e["status"] for e in snap["events"] if e["kind"] == "status"]
    assert statuses and any(st["angles"]["level"] == "OK" for st in statuses)
    assert all(st["lidar"]["level"] in ("WARN", "STALE") for st in statuses)
    assert snap["status"]["lidar"]["missing_ticks"] > 0 and snap["status"]["angles"]["missing_ticks"] == 0
    assert f"{STEPS + 1} beliefs" in out, out


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
