"""The HTTP server the service runs in: uvicorn, configured from :class:`Settings`, with a deadline on
every request's head, which uvicorn lacks.

uvicorn closes idle keep-alive connections, and the app answers a body that stalls with 408
(``UAVPLAN_BODY_TIMEOUT_S``). Nothing in uvicorn times the head (request line and headers): a client
that connects and sends nothing, or half a header, holds its connection for as long as it likes.
Since uvicorn's connection cap (``UAVPLAN_LIMIT_CONCURRENCY``) counts such connections, as many of
them as the cap make a worker answer every other client 503, ``/healthz`` included, for as long as
they stay (the slowloris attack). :class:`HeadTimeoutH11Protocol` is uvicorn's own h11 protocol with
one timer: a request's head must be complete within ``UAVPLAN_HEADER_TIMEOUT_S`` of the connection
opening, or of its first byte on a kept-alive connection; otherwise the connection is answered 408
and closed. The time counts the whole head, not the gap between bytes, so a client that trickles a
byte at a time gains nothing.
"""

from __future__ import annotations

import asyncio
import functools
import logging

import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol

from uavplan.service.settings import Settings

logger = logging.getLogger("uavplan.access")

REQUEST_TIMEOUT = b"HTTP/1.1 408 Request Timeout\r\nconnection: close\r\ncontent-length: 0\r\n\r\n"


@functools.cache
def header_timeout_s() -> float:
    """The worker's head deadline, read once per process from the environment as the app is."""
    return Settings().header_timeout_s


class HeadTimeoutH11Protocol(H11Protocol):
    """uvicorn's h11 protocol, and a connection whose request head is not complete in time is
    answered 408 and closed. It tells a head from a body by uvicorn's ``cycle`` (the request in
    progress: None before the first, complete between requests); the head-deadline tests in
    ``tests/test_overload.py`` fail if a uvicorn release changes that."""

    _head_timer: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._await_head()

    def data_received(self, data: bytes) -> None:
        if self._head_timer is None and self._between_requests():
            self._await_head()  # the first byte of a kept-alive connection's next request
        super().data_received(data)

    def handle_events(self) -> None:
        before = self.cycle
        super().handle_events()
        if self.cycle is not before:  # a request's head is complete: its body has its own timeout
            self._stop_waiting()

    def connection_lost(self, exc: Exception | None) -> None:
        self._stop_waiting()
        super().connection_lost(exc)

    def _between_requests(self) -> bool:
        return self.cycle is None or self.cycle.response_complete

    def _await_head(self) -> None:
        self._stop_waiting()
        self._head_timer = self.loop.call_later(header_timeout_s(), self._head_too_slow)

    def _stop_waiting(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None

    def _head_too_slow(self) -> None:
        self._head_timer = None
        if self.transport.is_closing() or not self._between_requests():
            return
        logger.warning("request head not complete within %.1f s: connection closed", header_timeout_s())
        self.transport.write(REQUEST_TIMEOUT)
        self.transport.close()


def serve(host: str | None = None, port: int | None = None, workers: int | None = None) -> None:
    """Runs the service until it is stopped: uvicorn with the settings' address, workers, limits
    and timeouts, where ``host``, ``port`` and ``workers`` override the settings when given."""
    s = Settings()
    uvicorn.run(
        "uavplan.service.app:app",
        host=host or s.host,
        port=port if port is not None else s.port,
        workers=workers or s.workers,
        http=HeadTimeoutH11Protocol,
        log_level=s.log_level,
        # The app writes one JSON line per request (uavplan.access) in place of uvicorn's.
        access_log=False,
        proxy_headers=True,
        forwarded_allow_ips=s.forwarded_allow_ips,
        server_header=False,
        limit_concurrency=s.limit_concurrency,
        timeout_keep_alive=s.timeout_keep_alive_s,
        timeout_graceful_shutdown=s.timeout_graceful_shutdown_s,
    )
