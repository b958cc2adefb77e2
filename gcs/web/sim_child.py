"""The web server's simulated vehicle: :class:`gcs.sim_launcher.SimProcess` behind an async
face (`await start()`, `await stop()`), for `gcs serve --sim`.

The web app never imports the simulator: it runs it as a separate program speaking MAVLink,
exactly as it would talk to PX4 SITL (ports, process group, readiness, die-with-parent and
stopping are the launcher's; `start_async` spawns on the event loop's thread, which lives as
long as the server). The stop's grace period runs in a worker thread. Its log level is
WARNING; what it logged is re-logged here when it stops.

Signed (`gcs serve --sim --signing-key FILE`): ``--signing-key FILE`` in ``extra_args`` gives
the child the key (it then signs everything it sends and, PX4's MAV_SIGN_CFG 1, handles only
signed frames or PX4's unsigned accept list), and this side starts a
:class:`gcs.offboard.signing_proxy.SigningProxy` with the same key in front of it, so `url`
is the proxy's and MAVSDK flies a signed vehicle. The key stays in this process and the
child; it is never logged (only its id) and never reaches the browser.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from pathlib import Path
from typing import Any

from gcs.sim_launcher import READY_TIMEOUT_S, STOP_GRACE_S, SimLaunchError, SimProcess

log = logging.getLogger(__name__)


class SimChild:
    """One simulator process for the web server. api_port: where it sends our MAVLink (0: a
    free port); gcs_port: its ground-station port (QGroundControl may listen there; None:
    disabled); speed: simulated seconds per wall-clock second; extra_args: more `sim_bridge`
    options."""

    def __init__(
        self,
        api_port: int = 0,
        gcs_port: int | None = None,
        speed: float = 1.0,
        extra_args: tuple[str, ...] = (),
    ) -> None:
        self._proc = SimProcess(speed=speed, extra_args=extra_args, api_port=api_port,
                                gcs_port=gcs_port, log_level="WARNING")
        self.signing_key_file = signing_key_in(extra_args)
        self._proxy: Any = None  # SigningProxy once started signed
        self._proxy_url: str | None = None

    @property
    def api_port(self) -> int:
        """The UDP port MAVSDK listens on."""
        return self._proc.api_port

    @property
    def url(self) -> str:
        """The MAVSDK URL to reach this simulator (signed: the signing proxy's)."""
        if self.signing_key_file is not None:
            return self._proxy_url or ""
        return self._proc.url

    @property
    def signed(self) -> bool:
        """Whether this simulator was started with a signing key."""
        return self.signing_key_file is not None

    def signing_counters(self) -> dict[str, Any] | None:
        """The signing proxy's counters (frames each way, dropped by reason); None unsigned."""
        return None if self._proxy is None else self._proxy.counters()

    @property
    def pid(self) -> int | None:
        """The child's process id once started."""
        return self._proc.pid

    @property
    def running(self) -> bool:
        """Whether the child process is alive."""
        return self._proc.alive()

    def command(self) -> list[str]:
        """The argv that starts the simulator."""
        return self._proc.command()

    def exit_reason(self) -> str:
        """Why the child is not running (exit status and its last log lines)."""
        return self._proc.exit_reason()

    async def start(self, ready_timeout_s: float = READY_TIMEOUT_S) -> None:
        """Launch the child and wait until it sends; a failed start is logged and leaves
        `running` False (the caller reports `exit_reason()`)."""
        if self.running:
            return
        try:
            await self._proc.start_async(ready_timeout_s)
        except SimLaunchError as exc:
            log.error("simulator did not start: %s", exc)
            return
        if self.signing_key_file is not None and self._proxy is None:
            from gcs.offboard.signing_proxy import SigningProxyError, start_signing_link

            try:
                self._proxy_url, self._proxy = start_signing_link(self._proc.url,
                                                                  self.signing_key_file)
            except (SigningProxyError, OSError) as exc:
                log.error("cannot sign the simulator's link: %s", exc)
                await asyncio.to_thread(self._proc.stop, STOP_GRACE_S)

    async def stop(self, grace_s: float = STOP_GRACE_S) -> int | None:
        """SIGTERM, wait up to grace_s [s], then SIGKILL; returns the exit status."""
        if self._proxy is not None:
            with contextlib.suppress(Exception):
                await asyncio.to_thread(self._proxy.stop)
            self._proxy, self._proxy_url = None, None
        status = await asyncio.to_thread(self._proc.stop, grace_s)
        text = self._proc.log_text().strip()
        if text:
            log.warning("simulator log:\n%s", text[-4000:])
        return status


def signing_key_in(args: tuple[str, ...]) -> Path | None:
    """The FILE of ``--signing-key FILE`` (or ``--signing-key=FILE``) in simulator args."""
    for i, a in enumerate(args):
        if a == "--signing-key" and i + 1 < len(args):
            return Path(args[i + 1])
        if a.startswith("--signing-key="):
            return Path(a.split("=", 1)[1])
    return None
