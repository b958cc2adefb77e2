"""MAV_CMD_INJECT_FAILURE as PX4 SITL answers it (SYS_FAILURE_EN, the simulated sensors).

PX4: with SYS_FAILURE_EN = 0 every injection is DENIED (``mavlink_receiver.cpp``); enabled,
the simulator's sensor modules take the failures they can produce and ACK UNSUPPORTED for the
rest. Here: sensor units gyro, accel, mag, baro and GPS (FAILURE_UNIT 0..4) with type OFF (1)
mark the sensor unhealthy from now on (SYS_STATUS, pre-arm checks); GPS off also ends the
position estimate EKF2_NOAID_TOUT (5 s, PX4's default) later, when EKF2 stops dead-reckoning,
so the position-loss failsafe runs. Type OK (0) restores the unit. Everything else
(motors, battery, RC, other failure types) is UNSUPPORTED. Times are simulation seconds.
"""

from __future__ import annotations

import dataclasses

from sim_bridge.autopilot.outcomes import ACCEPTED, CommandOutcome, CommandResult, Severity

SENSOR_UNITS = {0: "gyro", 1: "accel", 2: "mag", 3: "baro", 4: "gps"}
FAILURE_OK, FAILURE_OFF = 0, 1
GPS_NOAID_TIMEOUT_S = 5.0  # EKF2_NOAID_TOUT default (5e6 us)


class FailureInjection:
    """Failure injection on the simulated sensors, mixed into ``Autopilot``.

    Uses from the host: ``core`` (its ``world`` and ``t_s``), ``_param``, ``_say``.
    """

    def inject_failure(self, now_s: float, unit: int, failure_type: int,
                       instance: int = 0) -> CommandOutcome:
        """One MAV_CMD_INJECT_FAILURE (FAILURE_UNIT, FAILURE_TYPE, instance)."""
        if int(self._param("SYS_FAILURE_EN")) != 1:
            return CommandOutcome(CommandResult.DENIED, "Failure injection disabled")
        sensor = SENSOR_UNITS.get(unit)
        if sensor is None or failure_type not in (FAILURE_OK, FAILURE_OFF):
            return CommandOutcome(CommandResult.UNSUPPORTED,
                                  f"failure unit {unit} type {failure_type} not simulated")
        from sim_bridge.world import SensorFault, TimeWindow  # the core's world model

        core = self.core
        world = core.world
        t = float(core.t_s)
        faults = tuple(_end(f, t) if f.sensor == sensor else f for f in world.sensor_faults)
        est = world.estimation
        invalid = est.invalid
        if sensor == "gps":
            invalid = tuple(_end_window(w, t) for w in invalid)
        if failure_type == FAILURE_OFF:
            faults += (SensorFault(sensor, TimeWindow(t, None)),)
            if sensor == "gps":
                invalid += (TimeWindow(t + GPS_NOAID_TIMEOUT_S, None),)
            self._say(Severity.WARNING, f"Failure injected: {sensor} off")
        else:
            self._say(Severity.INFO, f"Failure cleared: {sensor} ok")
        core.world = dataclasses.replace(
            world, sensor_faults=faults,
            estimation=dataclasses.replace(est, invalid=invalid))
        return ACCEPTED


def _end_window(w, t: float):
    """The window closed at ``t`` if it is open then (a restored unit)."""
    if w.contains(t) or (w.t_end_s is None and w.t_start_s > t):
        return dataclasses.replace(w, t_end_s=max(t, w.t_start_s))
    return w


def _end(fault, t: float):
    return dataclasses.replace(fault, window=_end_window(fault.window, t))
