"""``f2c dashboard``: a live web page of the running graph (views present, per-view information, belief variance,
episode return, rejected / late / inconsistent counts), served on loopback by default.

:mod:`.feed` (what the page shows, from the graph's messages; no rclpy), :mod:`.server` (the aiohttp app: the page,
plotly.js from the plotly package, a JSON snapshot and a server-sent-event stream), :mod:`.node` (the rclpy node
that feeds it and the command line).
"""
