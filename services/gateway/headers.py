"""Security headers on every response of the gateway (plain ASGI: no response is wrapped).

The operator terminal is one page of the gateway's own scripts and styles: no inline script,
no other origin. Its content security policy lets nothing else run, load or frame it, so an
injected script cannot run to read the token it keeps for the tab::

    default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:;
    connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self';
    frame-ancestors 'none'

(the page sets element styles through the CSSOM, which the policy allows, never a ``style``
attribute). ``/docs``, Swagger UI from the gateway's own copy (:mod:`services.gateway.docs`), runs
under the same policy. Every response also says ``nosniff`` and sends no referrer.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send

POLICY = "; ".join(
    (
        "default-src 'self'",
        "script-src 'self'",
        "style-src 'self'",
        "img-src 'self' data:",
        "connect-src 'self'",
        "object-src 'none'",
        "base-uri 'none'",
        "form-action 'self'",
        "frame-ancestors 'none'",
    )
)
EVERY = ((b"x-content-type-options", b"nosniff"), (b"referrer-policy", b"no-referrer"))
PAGE = ((b"content-security-policy", POLICY.encode()), (b"x-frame-options", b"DENY"))


class SecurityHeaders:
    """Adds :data:`EVERY` and :data:`PAGE` to every response."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def sent(message: Message) -> None:
            if message["type"] == "http.response.start":
                have = {k.lower() for k, _ in message.get("headers", ())}
                message["headers"] = [*message.get("headers", ()), *(h for h in EVERY + PAGE if h[0] not in have)]
            await send(message)

        await self.app(scope, receive, sent)
