"""The browser monitor: ``ethobt run TASK --serve`` (live) and ``ethobt replay TRACE --serve``.

:mod:`~ethobt.monitor.live` is an observer of the tick loop that keeps the latest tick as a
trace line (format of :mod:`ethobt.traces.records`) and pauses, steps or paces the loop;
:mod:`~ethobt.monitor.server` is the starlette application (JSON, server-sent events) served by
uvicorn on 127.0.0.1, behind :mod:`~ethobt.monitor.guard` (Host, Origin, token, headers), with
its bodies and replies in :mod:`~ethobt.monitor.api`; ``static/`` is the page (plain HTML, JS
and CSS, no network), :mod:`~ethobt.monitor.snapshot` its tick as text.
"""
