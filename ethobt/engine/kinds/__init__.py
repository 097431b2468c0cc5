"""The built-in action-pattern kinds, one file each: model, runtime, declaration.

Each registers as a plug-in's kind does, through an ``ethobt.patterns`` entry point
(pyproject.toml); nothing else in ethobt lists them.
"""
