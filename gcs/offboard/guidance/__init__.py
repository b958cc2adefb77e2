"""The decision core the runner ticks: ``GuidanceLoop`` (live controls, mode and stale
guards, estimate-reset detection, transit, the controller plug-in) and the safety guards on
every setpoint. Pure by folder: no I/O, no asyncio (tests/test_architecture_imports.py)."""
