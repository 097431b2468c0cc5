"""The version of ethobt: one literal, read by setuptools (pyproject.toml) and traces."""

__version__ = "0.1.0"
