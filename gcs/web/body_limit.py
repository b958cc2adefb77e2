"""ASGI middleware: the token before the body, and a body size limit enforced while reading.

Every request that carries a body (POST, PUT, PATCH) goes to a token-protected route, so:

1. without the right `Authorization: Bearer` token it is answered 401 at once, before a
   single body byte is read or parsed (a 50 MB array used to be parsed before its 401);
2. a declared `Content-Length` over ``max_bytes`` is answered 413 at once;
3. otherwise the body is read chunk by chunk and the request is answered 413 as soon as it
   passes ``max_bytes`` (chunked uploads without a length cannot get past it either); the
   bounded body is then replayed to the app, which parses it.

The token check itself stays in the routes too (gcs.web.deps); this is the early gate.
"""

from __future__ import annotations

import json

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from gcs.web.auth import token_matches
from gcs.web.settings import WebSettings

BODY_METHODS = {"POST", "PUT", "PATCH"}


async def _answer(send: Send, status: int, detail: str, extra: list | None = None) -> None:
    """A refusal sent before the body was read. ``Connection: close``: the server then drops
    the connection instead of draining the unread body on the event loop to keep it alive
    (a 50 MB upload drained that way stalled the loop up to 0.6 s, docs/security.md)."""
    body = json.dumps({"detail": detail}).encode()
    headers = [(b"content-type", b"application/json"),
               (b"content-length", str(len(body)).encode()), (b"connection", b"close"),
               *(extra or [])]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


class BodyLimit:
    """See the module docstring; ``settings`` gives the token and ``max_body_bytes``."""

    def __init__(self, app: ASGIApp, settings: WebSettings) -> None:
        self.app = app
        self.settings = settings

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] not in BODY_METHODS:
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1")
                   for k, v in scope.get("headers", [])}
        scheme, _, token = headers.get("authorization", "").partition(" ")
        if scheme.lower() != "bearer" or not token.strip():
            await _answer(send, 401, "missing token: send 'Authorization: Bearer <token>'",
                          [(b"www-authenticate", b"Bearer")])
            return
        if not token_matches(token.strip(), self.settings):
            await _answer(send, 401, "wrong token", [(b"www-authenticate", b"Bearer")])
            return
        limit = self.settings.max_body_bytes
        declared = headers.get("content-length")
        if declared is not None:
            if not declared.isdigit():
                await _answer(send, 400, "Content-Length is not a number")
                return
            if int(declared) > limit:
                await _answer(send, 413, f"body of {declared} bytes; at most {limit}")
                return
        chunks, size = [], 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > limit:
                await _answer(send, 413, f"body over {limit} bytes")
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)
