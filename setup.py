"""Builds the optional compiled kernels (sim_bridge/_hotloop*.c); everything else is in
pyproject.toml. `optional=True`: without a C compiler or Python's headers the install goes
on and the simulator runs its pure-Python reference path (sim_bridge/hotloop.py)."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "sim_bridge._hotloop",
            ["sim_bridge/_hotloop.c", "sim_bridge/_hotloop_outer.c"],
            depends=["sim_bridge/_hotloop.h"],
            # no fused multiply-add: every product rounded as Python rounds it (same bits)
            extra_compile_args=["-O2", "-ffp-contract=off"],
            optional=True,
        )
    ]
)
