"""The web server's simulated vehicle: :class:`gcs.sim_launcher.SimProcess` behind an async
face (`await start()`, `await stop()`), for `gcs serve --sim`.

The web app never imports the simulator: it runs it as a separate program speaking MAVLink,
exactly as it would talk to PX4 SITL (ports, process group, readiness, die-with-parent and
stopping are the launcher's; `start_async` spawns on the event loop's thread, which lives as
long as the server). The stop's grace period runs in a worker thread. Its log level is
WARNING; what it logged is re-logged here when it stops.
"""

from __future__ import annotations

import asyncio
import logging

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

    @property
    def api_port(self) -> int:
        """The UDP port MAVSDK listens on."""
        return self._proc.api_port

    @property
    def url(self) -> str:
        """The MAVSDK URL to reach this simulator."""
        return self._proc.url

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

    async def stop(self, grace_s: float = STOP_GRACE_S) -> int | None:
        """SIGTERM, wait up to grace_s [s], then SIGKILL; returns the exit status."""
        status = await asyncio.to_thread(self._proc.stop, grace_s)
        text = self._proc.log_text().strip()
        if text:
            log.warning("simulator log:\n%s", text[-4000:])
        return status
