"""What every HTTP request passes before a route sees it (pure ASGI middleware).

In this order, each refusal in the one error format:

1. the token and the role of the route (401, 403), before any byte of the body is read, so
   that a request without a valid token never learns anything about its body;
2. the body's size: ``Content-Length`` above the limit, or more bytes while it streams (413);
   JSON bodies have a smaller limit than uploads (:class:`~shared.limits.Limits`);
3. a JSON body is parsed once here and refused (422) when it is not JSON, nests too deep,
   holds a lone surrogate, a string too long, an integer beyond +-2**53 or a non-finite
   number; then the route parses the same bytes (replayed) as usual.
"""

from __future__ import annotations

import json
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from fastapi.dependencies.models import Dependant
from fastapi.routing import APIRoute
from starlette.routing import BaseRoute, Match
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from services.gateway.auth import CHECKS, Unauthorized, authorize
from services.gateway.config import GatewayConfig
from services.gateway.errors import response_of, unauthorized
from shared.errors import Excerpt, Forbidden, InvalidInput, TooLarge
from shared.limits import Limits, check_document


def flat(routes: list[BaseRoute]) -> list[BaseRoute]:
    """Every route, those of included routers among them (they are included without a prefix)."""
    out: list[BaseRoute] = []
    for r in routes:
        inner = getattr(r, "original_router", None)  # FastAPI's included router
        out.extend(flat(inner.routes) if inner is not None else [r])
    return out


def route_action(route: BaseRoute) -> str | None:
    """The action a route's ``require`` dependency asks for (None: no token needed)."""
    if not isinstance(route, APIRoute):
        return None
    stack: list[Dependant] = [route.dependant]
    while stack:
        d = stack.pop()
        if d.call is not None and d.call in CHECKS:
            return CHECKS[d.call]
        stack.extend(d.dependencies)
    return None


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not JSON")


def parse_json(body: bytes, limits: Limits) -> Any:
    """A JSON document checked against ``limits`` (:func:`shared.limits.check_document`)."""
    try:
        doc = json.loads(body, parse_constant=_refuse_constant)
    except RecursionError:
        raise InvalidInput("body", f"a JSON document nested at most {limits.json_depth} deep") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise InvalidInput("body", "a valid JSON document (UTF-8)", str(exc)[:60]) from None
    check_document(doc, max_depth=limits.json_depth, max_chars=limits.string_chars, field="body")
    return doc


ROUTES_REMEMBERED = 4096
"""(method, path) pairs whose route action the guard remembers."""


class Guard:
    """The middleware; ``config`` gives the token settings now (they are reloaded on SIGHUP),
    ``routes`` the application's routes (matched as the router will)."""

    def __init__(
        self,
        app: ASGIApp,
        *,
        config: Callable[[], GatewayConfig],
        limits: Limits,
        routes: Callable[[], list[BaseRoute]],
    ) -> None:
        self.app, self.config, self.limits, self.routes = app, config, limits, routes
        self._table: list[tuple[BaseRoute, str | None]] | None = None
        # (method, path) -> the route and its action
        self._seen: OrderedDict[tuple[str, str], tuple[BaseRoute | None, str | None]] = OrderedDict()

    def _action(self, scope: Scope) -> str | None:
        """The action of the route the router will pick (the same routes, matched in order; the
        answer for a method and path is remembered, as routes do not change). The route goes
        into ``scope``, so a request refused here is counted under its route, not as unmatched."""
        key = (str(scope.get("method", "")), str(scope.get("path", "")))
        if key in self._seen:
            self._seen.move_to_end(key)
            found = self._seen[key]
        else:
            if self._table is None:  # the routes are complete once the first request arrives
                self._table = [(r, route_action(r)) for r in flat(self.routes())]
            found = next(((r, a) for r, a in self._table if r.matches(scope)[0] is Match.FULL), (None, None))
            self._seen[key] = found
            while len(self._seen) > ROUTES_REMEMBERED:
                self._seen.popitem(last=False)
        route, action = found
        if route is not None:
            scope["route"] = route
        return action

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        try:
            action = self._action(scope)
            if action is not None:
                authorize(self.config(), headers.get("authorization"), action)
            body = await self._body(headers, receive)
        except Unauthorized:
            await unauthorized()(scope, receive, send)
            return
        except (Forbidden, InvalidInput) as exc:
            await response_of(exc)(scope, receive, send)
            return
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _body(self, headers: dict[str, str], receive: Receive) -> bytes:
        kind = headers.get("content-type", "").split(";")[0].strip().lower()
        is_json = kind == "application/json" or kind.endswith("+json") or not kind
        limit = self.limits.json_bytes if is_json else self.limits.body_bytes
        length = headers.get("content-length", "")
        if length.isdigit() and int(length) > limit:
            raise TooLarge("body", f"a request body of at most {limit:,} bytes", Excerpt(f"{int(length):,} bytes"))
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                break
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > limit:
                raise TooLarge(
                    "body", f"a request body of at most {limit:,} bytes", Excerpt(f"more than {limit:,} bytes")
                )
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        if is_json and body.strip():
            parse_json(body, self.limits)
        return body
