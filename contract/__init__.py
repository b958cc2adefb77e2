"""What crosses the ground/aircraft line, defined once.

The ground station (``gcs``) and the aircraft (``sim_bridge``, or a real PX4 behind MAVLink)
both import this package; it imports neither (numpy and the standard library only). It holds:

- ``contract.setpoints``: the setpoint kinds, one per PX4 offboard control mode, and
  ``setpoint_kind``;
- ``contract.modes``: PX4 flight modes in PX4's own (main, sub) encoding, with the labels
  MAVSDK and the user interfaces show, and MAVLink landed states;
- ``contract.state``: rigid-body snapshots (truth or estimate) of the aircraft;
- ``contract.telemetry``: what a ground station knows of a vehicle (``VehicleSnapshot``);
- ``contract.frames`` (plain-float quaternions, for hot loops) and ``contract.so3`` (numpy
  rotation matrices, for the controllers): the one rotation and angle-wrap implementation;
- ``contract.geodetic``: PX4's local-frame projection between geodetic and local NED.

Frames and units everywhere: local NED metres, m/s, m/s^2; body FRD; quaternions (w, x, y, z)
rotating body FRD into NED; radians; ``None`` means "not set" (PX4's NaN).
"""
