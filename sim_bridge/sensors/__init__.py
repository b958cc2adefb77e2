"""Range sensing on the simulated airframe, as PX4 gets it (docs/world-format.md "sensors").

``raycast``: pure geometry, horizontal rays against the world's cylinders and boxes;
``config``: the world file's sensor section (a forward rangefinder, a 72-sector planar
scanner, noise, range limits, rates, dropouts, false echoes); ``rig``: the run-time sensors
(seeded noise, their own sample rate) producing ``RangeFrame`` values and the MAVLink
DISTANCE_SENSOR / OBSTACLE_DISTANCE field values PX4 forwards; ``suite``: the rig plus the
moving-obstacle contact check, sampled from a SimCore's true state outside the core.
"""
