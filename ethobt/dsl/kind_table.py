"""A table of the kinds of one entry-point group, loaded lazily by name, and the near-match
messages every "unknown name" error uses (:mod:`ethobt.dsl.registry` holds the tables)."""

from __future__ import annotations

import difflib
from collections.abc import Callable, Iterable, Mapping
from importlib import metadata
from typing import Generic, Protocol, TypeVar

from ethobt.base.errors import EthobtError


class _Named(Protocol):
    @property
    def name(self) -> str: ...


K = TypeVar("K", bound=_Named)


class RegistryError(EthobtError, ValueError):
    """A kind is declared badly, twice, or not at all."""


def _dist_name(entry: metadata.EntryPoint) -> str:
    """The name of the distribution that declares ``entry`` ("" if none is known)."""
    return entry.dist.name if entry.dist is not None else ""


class Kinds(Generic[K]):
    """The kinds of one entry-point group, by name: the names come from the entry points
    without loading them, and a kind loads the first time it is asked for. A kind is built
    in when an entry point of the ``ethobt`` distribution names it. A distribution's entry
    points are taken by name, not in the order its metadata lists them (which depends on the
    tool that built it), so the schema and the reference are the same bytes wherever ethobt
    is installed; distributions keep the order in which they are found."""

    def __init__(self, group: str, what: str, check: Callable[[object], K]) -> None:
        self.group, self.what, self._check = group, what, check
        self._kinds: dict[str, K] = {}
        self._entries: dict[str, metadata.EntryPoint] | None = None

    def entries(self) -> dict[str, metadata.EntryPoint]:
        if self._entries is None:
            found = list(metadata.entry_points(group=self.group))
            first: dict[str, int] = {}  # each distribution's place, as found
            for e in found:
                first.setdefault(_dist_name(e), len(first))
            found.sort(key=lambda e: (first[_dist_name(e)], e.name))
            self._entries = {e.name: e for e in found}
        return self._entries

    def names(self, plugins: bool = True) -> list[str]:
        """Every known name (entry points first, each distribution's by name; then kinds added
        in code, in the order added), loaded or not."""
        known = [*self.entries(), *(n for n in self._kinds if n not in self.entries())]
        return known if plugins else [n for n in known if self.builtin(n)]

    def builtin(self, name: str) -> bool:
        entry = self.entries().get(name)
        return entry is not None and _dist_name(entry) == "ethobt"

    def add(self, kind: object) -> K:
        checked = self._check(kind)
        old = self._kinds.get(checked.name)
        if old is not None and old is not checked:
            raise RegistryError(f"{self.what} '{checked.name}' is registered twice")
        self._kinds[checked.name] = checked
        return checked

    def get(self, name: str) -> K | None:
        """The kind called ``name``, loaded now if need be; None if no one declares it."""
        if name not in self._kinds and name in self.entries():
            entry = self.entries()[name]
            try:
                kind = self._check(entry.load())
                if kind.name != name:
                    raise RegistryError(f"it declares '{kind.name}'")
                self.add(kind)
            except (ImportError, AttributeError, RegistryError) as err:
                where = f"entry point '{name}' of {self.group} ({entry.value})"
                raise RegistryError(f"{where}: {err}") from None
        return self._kinds.get(name)

    def __getitem__(self, name: str) -> K:
        found = self.get(name)
        if found is None:
            raise RegistryError(unknown(self.what, name, self.names()))
        return found

    def all(self, plugins: bool = True) -> dict[str, K]:
        """Every kind, loaded, in the order of :meth:`names`, which does not depend on what
        was loaded before (``plugins=False``: the built-in ones only)."""
        return {name: self[name] for name in self.names(plugins)}

    def loaded(self) -> Mapping[str, K]:
        return self._kinds


def nearest(name: str, known: Iterable[str]) -> str | None:
    """The closest known name to a misspelt one, if any is close."""
    found = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return found[0] if found else None


def unknown(what: str, name: str, known: Iterable[str], where: str = "") -> str:
    """``unknown <what> 'x'<where> (known: a, b; did you mean 'a'?)``."""
    names = sorted(known)
    close = nearest(name, names)
    hint = f"; did you mean '{close}'?" if close else ""
    return f"unknown {what} '{name}'{where} (known: {', '.join(names) or 'none'}{hint})"
