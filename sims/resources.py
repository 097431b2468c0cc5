"""The package's data files (URDFs), found through :mod:`importlib.resources`.

pybullet needs a file-system path; :func:`importlib.resources.as_file` gives one wherever
``sims`` is installed (a temporary copy, kept until the process ends, if it is zipped).
"""

from __future__ import annotations

import atexit
from contextlib import ExitStack
from importlib import resources

_opened = ExitStack()
atexit.register(_opened.close)


def urdf_path(name: str) -> str:
    """The path of ``sims/assets/<name>`` for ``pybullet.loadURDF``."""
    resource = resources.files("ethobt.sims").joinpath("assets", name)
    return str(_opened.enter_context(resources.as_file(resource)))
