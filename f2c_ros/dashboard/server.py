"""The dashboard's web server (aiohttp): the page, plotly.js, a JSON snapshot and a live event stream.

=====================  ===========================================================================================
route                  what
=====================  ===========================================================================================
``/``                  the page (``page.html``): four plotly.js charts and a table, live
``/plotly.min.js``     plotly.js from the installed ``plotly`` package (served locally: no CDN, works offline)
``/api/snapshot``      :meth:`f2c_ros.dashboard.feed.DashboardFeed.snapshot` as JSON
``/api/stream``        server-sent events (``text/event-stream``): every new feed event as one ``data:`` JSON line
                       with its ``id`` (``?since=SEQ`` or the ``Last-Event-ID`` header resumes after SEQ), polled
                       every ``period_s``; a comment line every 10 s keeps idle connections open
=====================  ===========================================================================================
"""
from __future__ import annotations

import asyncio
import json
from pathlib import Path

from aiohttp import web

from f2c_ros.dashboard.feed import DashboardFeed

__all__ = ["make_app", "plotly_js_path"]

PAGE = Path(__file__).with_name("page.html")


def plotly_js_path() -> Path:
    """plotly.min.js of the installed plotly package."""
    import plotly

    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the plotly package has no plotly.min.js")
    return path


def make_app(feed: DashboardFeed, title: str = "F2C", period_s: float = 0.25) -> web.Application:
    """The aiohttp application serving ``feed``."""
    page = PAGE.read_text().replace("{{TITLE}}", title)
    js = plotly_js_path()

    async def index(request: web.Request) -> web.Response:
        return web.Response(text=page, content_type="text/html")

    async def plotly_js(request: web.Request) -> web.FileResponse:
        return web.FileResponse(js, headers={"Content-Type": "application/javascript",
                                             "Cache-Control": "max-age=86400"})

    async def snapshot(request: web.Request) -> web.Response:
        return web.json_response(feed.snapshot())

    async def stream(request: web.Request) -> web.StreamResponse:
        try:
            seq = int(request.query.get("since", request.headers.get("Last-Event-ID", "0")))
        except ValueError:
            raise web.HTTPBadRequest(text="since must be an integer event number") from None
        resp = web.StreamResponse(headers={"Content-Type": "text/event-stream", "Cache-Control": "no-cache",
                                           "X-Accel-Buffering": "no"})
        await resp.prepare(request)
        idle = 0.0
        try:
            while True:
                events = feed.events_since(seq)
                if events:
                    chunk = "".join(f"id: {e['seq']}\ndata: {json.dumps(e, separators=(',', ':'))}\n\n"
                                    for e in events)
                    await resp.write(chunk.encode())
                    seq = events[-1]["seq"]
                    idle = 0.0
                elif idle >= 10.0:
                    await resp.write(b": keep-alive\n\n")
                    idle = 0.0
                await asyncio.sleep(period_s)
                idle += period_s
        except (ConnectionResetError, asyncio.CancelledError):
            pass
        return resp

    app = web.Application()
    app.add_routes([web.get("/", index), web.get("/plotly.min.js", plotly_js), web.get("/api/snapshot", snapshot),
                    web.get("/api/stream", stream)])
    return app
