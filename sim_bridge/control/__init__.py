"""The aircraft's control laws as PX4 computes them: position control, attitude and rate
control, control allocation (sequential desaturation) and the flight tasks behind the auto
modes. Pure by folder: every module here takes and returns plain values and imports no I/O
(tests/test_architecture_imports.py checks it); SimCore in ``sim_bridge.core`` runs them."""
