"""The monitor's JSON API: its version, the request bodies as pydantic models, and replies.

Every JSON reply carries ``"api": API`` (docs/monitor.md, "The JSON API"); a request the API
refuses gets ``{"api": 1, "error": "..."}`` with a 4xx status, never a 500. A body is read at
most :data:`MAX_BODY` bytes: a larger ``Content-Length`` is refused before anything is read,
and a body without one is counted as it streams in.
"""

from __future__ import annotations

from typing import Annotated, Literal, TypeVar

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError
from starlette.requests import Request
from starlette.responses import Response

from ethobt.engine.settings import check_speed
from ethobt.traces.writer import dumps

#: The version of the reply shapes below; it grows when a shape changes incompatibly.
API = 1
#: The largest request body read (bytes): a layout request of a 100,000-DBM SBM fits.
MAX_BODY = 1_000_000
#: The longest SBM name a layout request may name.
MAX_NAME = 1_000


class BodyRefused(Exception):
    """A request body that is too large or not what the route takes: the status and why."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


class _Body(BaseModel):
    """Strict JSON: no coercion of strings to numbers, no unknown keys, finite numbers."""

    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False, frozen=True)


def _speed(value: float) -> float:
    return check_speed(value)


class ControlBody(_Body):
    """``POST /api/control``: ``{"action": "pause" | "resume" | "step" | "speed",
    "speed": ticks per second (0: no limit)}``; ``speed`` may come with any action."""

    action: Literal["pause", "resume", "step", "speed"]
    speed: Annotated[float, AfterValidator(_speed)] | None = None


class LayoutBody(_Body):
    """``POST /api/layout``: ``{"sbm": name, "collapsed": [DBM index, ...]}``."""

    sbm: str = Field(max_length=MAX_NAME)
    collapsed: list[Annotated[int, Field(ge=0)]] = Field(default_factory=list)


Model = TypeVar("Model", bound=_Body)


async def read_body(request: Request, model: type[Model]) -> Model:
    """The request's body as ``model``, read at most :data:`MAX_BODY` bytes; raises
    :class:`BodyRefused` (413 too large, 400 not valid JSON or not the model)."""
    declared = request.headers.get("content-length")
    if declared is not None and (not declared.isdigit() or int(declared) > MAX_BODY):
        raise BodyRefused(413, f"request body over {MAX_BODY} bytes (Content-Length {declared})")
    chunks: list[bytes] = []
    size = 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_BODY:
            raise BodyRefused(413, f"request body over {MAX_BODY} bytes")
        chunks.append(chunk)
    try:
        return model.model_validate_json(b"".join(chunks))
    except ValidationError as err:
        raise BodyRefused(400, _first_error(err)) from None


def _first_error(err: ValidationError) -> str:
    """One line: where in the body, and what is wrong (pydantic's first error)."""
    first = err.errors(include_url=False, include_input=False)[0]
    where = ".".join(str(part) for part in first["loc"]) or "body"
    more = err.error_count() - 1
    return f"{where}: {first['msg']}" + (f" (and {more} more)" if more > 0 else "")


def reply(data: object, status: int = 200) -> Response:
    """A JSON reply: ``data`` (an object) with ``"api"`` first."""
    body = {"api": API, **data} if isinstance(data, dict) else {"api": API, "data": data}
    return Response(dumps(body), status_code=status, media_type="application/json")


def refuse(status: int, message: str) -> Response:
    """A refusal: ``{"api": 1, "error": message}`` with its status."""
    return reply({"error": message}, status)
