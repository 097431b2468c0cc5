"""The one compiled part: the RNNPB step kernel (ethobt/rnnpb/kernel.py).

Everything else is in pyproject.toml. ``optional=True``: without a C compiler the install
goes on, and ``--kernel numpy`` (the default) runs as before.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "ethobt.rnnpb._stepkernel",
            ["ethobt/rnnpb/_stepkernel.c"],
            depends=["ethobt/rnnpb/_stepkernel_loops.h"],
            extra_compile_args=["-O3", "-fno-math-errno", "-fno-trapping-math", "-Wno-psabi"],
            optional=True,
        )
    ]
)
