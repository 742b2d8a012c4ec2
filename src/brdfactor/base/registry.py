"""One registry type for everything pluggable: maps, layouts, solvers, formats, models,
baselines, methods, parameterisations, meshes.

A :class:`Registry` is a read-only mapping ``name -> entry`` with

* ``registry[name]``: the entry; an unknown name raises
  :class:`~brdfactor.errors.UnknownChoiceError` (a :class:`~brdfactor.errors.SpecError`
  and a ``KeyError``) whose message lists the valid names (``registry.get(name)``
  returns None instead, as for any mapping);
* :attr:`Registry.choices`: the names, for argparse ``choices=`` and for tests that
  parametrise over every registered entry;
* :meth:`Registry.help`: one line per entry (its ``description``, else the first line
  of its docstring), for ``--help`` texts and ``brdfactor sources``.

Entries come from :meth:`Registry.register` (also a decorator) or, lazily on first use,
by *discovery*: every public module of a package (not ``tests``, not ``_private``)
that defines the registry's attribute (a list of entries, or a dict name -> entry)
contributes them. Adding a
module is then all it takes to register something:

>>> from brdfactor.base.registry import Registry
>>> colours = Registry("colour", key=lambda c: c[0], describe=lambda c: c[1])
>>> _ = colours.register(("red", "long wavelengths"))
>>> colours["red"]
('red', 'long wavelengths')
>>> colours["blue"]
Traceback (most recent call last):
...
brdfactor.errors.UnknownChoiceError: unknown colour 'blue'; valid choices: red
"""
from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable, Iterator, Mapping

from ..errors import SpecError, unknown_choice

def _default_key(entry) -> str:
    for attr in ("name", "map_name", "model_name", "NAME"):
        value = getattr(entry, attr, None)
        if isinstance(value, str) and value:
            return value
    raise TypeError(f"cannot tell the registry name of {entry!r}; pass key=")


def _default_describe(entry) -> str:
    text = getattr(entry, "description", None)
    if isinstance(text, str) and text:
        return text
    doc = getattr(entry, "__doc__", None) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def discover_modules(package: str) -> list:
    """The public modules of *package* (sorted by name; ``tests`` and ``_x`` skipped)."""
    pkg = importlib.import_module(package)
    mods = []
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("_") or info.name == "tests":
            continue
        mods.append(importlib.import_module(f"{package}.{info.name}"))
    return mods


class Registry(Mapping):
    """Named entries of one kind; see the module docstring.

    Parameters
    ----------
    kind : str
        What the entries are, for messages ("map", "layout", ...).
    entries : iterable, optional
        Entries registered at once.
    key : callable(entry) -> str, optional
        The entry's name (default: its ``name``, ``map_name``, ``model_name`` or ``NAME``).
    describe : callable(entry) -> str, optional
        One line about the entry (default: its ``description`` or docstring's first line).
    discover : (package, attribute), optional
        Lazily add the entries listed in ``attribute`` of every public module of ``package``.
    """

    def __init__(self, kind: str, entries=(), *, key: Callable | None = None,
                 describe: Callable | None = None, discover: tuple | None = None):
        self.kind = kind
        self._key = key or _default_key
        self._describe = describe or _default_describe
        self._discover = discover
        self._entries: dict = {}
        for e in entries:
            self.register(e)

    # -- filling --
    def register(self, entry, name: str | None = None):
        """Add *entry* under *name* (default: its key); returns *entry* (decorator use)."""
        name = self._key(entry) if name is None else name
        if name in self._entries and self._entries[name] is not entry:
            raise SpecError(f"{self.kind} {name!r} is registered twice")
        self._entries[name] = entry
        return entry

    def _load(self) -> dict:
        if self._discover is not None:
            package, attribute = self._discover
            self._discover = None  # before importing: modules may look entries up
            try:
                for mod in discover_modules(package):
                    found = getattr(mod, attribute, ())
                    if isinstance(found, Mapping):  # {name: entry}
                        for name, entry in found.items():
                            self.register(entry, name)
                    else:
                        for entry in found:
                            self.register(entry)
            except BaseException:
                self._discover = (package, attribute)
                raise
        return self._entries

    # -- the mapping --
    def __getitem__(self, name):
        entries = self._load()
        try:
            return entries[name]
        except (KeyError, TypeError):
            raise unknown_choice(self.kind, str(name), entries) from None

    def __contains__(self, name) -> bool:
        try:
            return name in self._load()
        except TypeError:
            return False

    def __iter__(self) -> Iterator[str]:
        return iter(self._load())

    def __len__(self) -> int:
        return len(self._load())

    def get(self, name, default=None):
        """The entry *name*, or *default* when there is none (as for any mapping; use
        ``registry[name]`` for an error that lists the valid names)."""
        return self[name] if name in self else default

    @property
    def choices(self) -> tuple:
        """The registered names, in registration order."""
        return tuple(self._load())

    def describe(self, name) -> str:
        """One line about entry *name*."""
        return self._describe(self[name])

    def help(self, indent: str = "") -> str:
        """One line per entry, ``name: description``."""
        return "\n".join(f"{indent}{n}: {self._describe(e)}".rstrip(": ") for n, e in self._load().items())

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {list(self._load())})"
