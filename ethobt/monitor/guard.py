"""What keeps the monitor a local web app that only its user drives (docs/monitor.md).

:class:`Guard` is plain ASGI middleware in front of every route:

- **Host** must name the bound address (``127.0.0.1:PORT``, ``localhost:PORT``,
  ``[::1]:PORT``): another name is a DNS-rebinding page, 400 and no data.
- **A state change** (any method but GET/HEAD) must come from this origin or from no browser
  at all: an ``Origin`` other than the bound address (``null`` included) or a
  ``Sec-Fetch-Site`` other than ``same-origin``/``none`` is 403; its ``Content-Type`` must be
  ``application/json`` (415), which no cross-origin form or "simple" fetch can send; and it must
  carry the session's random token in ``X-Ethobt-Token`` (403), which the page fetches from
  ``/api/token`` (a same-origin read no other site can make).
- **A declared body** over :data:`~ethobt.monitor.api.MAX_BODY` is 413 before it is read.
- **Every reply** gets a Content-Security-Policy without inline script, no framing,
  ``nosniff``, no referrer.
"""

from __future__ import annotations

import hmac
import secrets
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from ethobt.monitor.api import MAX_BODY, refuse

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
App = Callable[[Scope, Receive, Send], Awaitable[None]]

#: The header a state change carries the session's token in.
TOKEN_HEADER = "x-ethobt-token"
#: Script, style, pictures and connections from this origin only; nothing inline but style
#: set from script; never framed, no plug-ins, no base or form targets.
CSP = (
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
)
HEADERS = [
    (b"content-security-policy", CSP.encode()),
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (b"cross-origin-resource-policy", b"same-origin"),
    (b"cross-origin-opener-policy", b"same-origin"),
]
SAFE_METHODS = frozenset({"GET", "HEAD"})


def allowed_hosts(port: int) -> frozenset[str]:
    """The ``Host`` values of the bound address (the port may be left out only for 80)."""
    names = ("127.0.0.1", "localhost", "[::1]")
    hosts = {f"{name}:{port}" for name in names}
    return frozenset(hosts | (set(names) if port == 80 else set()))


class Guard:
    """The checks above, before ``app`` sees the request; the token is made per session."""

    def __init__(self, app: App) -> None:
        self.app = app
        self.token = secrets.token_urlsafe(24)
        self.port: int | None = None  # set once the socket is bound

    def origins(self) -> frozenset[str]:
        return frozenset(f"http://{host}" for host in allowed_hosts(self.port or 0))

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        why = self.refusal(scope)
        if why is not None:
            await refuse(*why)(scope, receive, _with_headers(send))
            return
        await self.app(scope, receive, _with_headers(send))

    def refusal(self, scope: Scope) -> tuple[int, str] | None:
        """The status and message of a request refused, or None."""
        headers: dict[str, str] = {}
        for key, value in scope["headers"]:
            name = key.decode("latin-1").lower()
            if name in headers and name in ("host", "origin", TOKEN_HEADER, "content-type"):
                return 400, f"more than one {name} header"
            headers[name] = value.decode("latin-1")
        if headers.get("host", "").lower() not in allowed_hosts(self.port or 0):
            return 400, "the Host header does not name this monitor (127.0.0.1, localhost, [::1])"
        if scope["method"] in SAFE_METHODS:
            return None
        origin = headers.get("origin")
        if origin is not None and origin.lower() not in self.origins():
            return 403, f"cross-origin request refused (Origin {origin[:100]})"
        if headers.get("sec-fetch-site", "same-origin") not in ("same-origin", "none"):
            return 403, "cross-site request refused (Sec-Fetch-Site)"
        kind = headers.get("content-type", "").split(";")[0].strip().lower()
        if kind != "application/json":
            return 415, "a request body must be Content-Type: application/json"
        if not hmac.compare_digest(headers.get(TOKEN_HEADER, "").encode(), self.token.encode()):
            return 403, f"missing or wrong {TOKEN_HEADER} header (GET /api/token gives it)"
        declared = headers.get("content-length", "0")
        if not declared.isdigit() or int(declared) > MAX_BODY:
            return 413, f"request body over {MAX_BODY} bytes (Content-Length {declared[:20]})"
        return None


def _with_headers(send: Send) -> Send:
    """``send`` with the security headers added to the response's start."""

    async def sending(message: Message) -> None:
        if message["type"] == "http.response.start":
            message["headers"] = [*message.get("headers", []), *HEADERS]
        await send(message)

    return sending
