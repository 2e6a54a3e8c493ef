"""One helper behind every registry: names to members, one error for a name it lacks.

A family of interchangeable parts (algorithms, encoders, frame samplers, rewards,
backends, presets...) is a ``Registry``: a read-only mapping from a name to a member,
in the order the names were given, with optional aliases (``xirl`` for ``tcc``) and a
short description per name for help texts. A name it lacks always fails the same way,
in one line that lists what it has::

    unknown {kind} {name!r}; known: a, b, c

so a mistyped name reads alike wherever it is looked up (a config, a flag, a file).
This module imports nothing of ours but the errors, so every layer (``config/``
included) may use it.

``get(name)`` is the lookup for a name that comes from a user (the registry's
``error`` on a miss); ``canonical(name)`` is for validators, which need a ValueError:
it returns the entry's own name (an alias resolved, a name matched case-insensitively
with ``fold_case``). ``registry[name]`` is a plain mapping lookup (a KeyError) for names
already validated.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any, Generic, TypeVar

from xirl_core.errors import XirlError

V = TypeVar("V")
W = TypeVar("W")


class UnknownNameError(XirlError, ValueError):
    """A name a registry lacks: an ``XirlError`` (one ``error:`` line in the CLI) and a
    ``ValueError`` (a pydantic validator turns it into the field's error)."""


def unknown_name_message(kind: str, name: Any, known: Iterable[str]) -> str:
    """The one line of every unknown name: ``unknown {kind} {name!r}; known: a, b, c``."""
    return f"unknown {kind} {name!r}; known: {', '.join(known)}"


def spoken_list(items: Sequence[str], last: str | None = "or") -> str:
    """``a, b or c`` (``last`` joins the last two; None: a comma, ``a, b, c``)."""
    if len(items) < 2 or last is None:
        return ", ".join(items)
    return f"{', '.join(items[:-1])} {last} {items[-1]}"


class Registry(Generic[V]):
    """Names (and their aliases) of one ``kind`` mapped to members, in the given order.

    ``entries``: name -> member; ``aliases``: alias -> name (an alias is accepted
    wherever its name is, and listed right after it); ``descriptions``: name -> a short
    phrase for help texts (``spoken``); ``error``: the exception ``get`` raises for a
    name the registry lacks (an ``XirlError`` subclass; default ``UnknownNameError``).
    """

    def __init__(
        self,
        kind: str,
        entries: Mapping[str, V] | None = None,
        *,
        aliases: Mapping[str, str] | None = None,
        descriptions: Mapping[str, str] | None = None,
        error: type[Exception] = UnknownNameError,
    ) -> None:
        self.kind = kind
        self.error = error
        self._members: dict[str, V] = {}
        self._aliases: dict[str, str] = {}
        self._descriptions: dict[str, str] = {}
        for name, member in (entries or {}).items():
            self.register(name, member, description=(descriptions or {}).get(name))
        for alias, name in (aliases or {}).items():
            self.add_alias(alias, name)
        if descriptions and not set(descriptions) <= set(self._members):
            extra = sorted(set(descriptions) - set(self._members))
            raise ValueError(f"{kind} registry: descriptions of no entry: {', '.join(extra)}")

    @classmethod
    def of_names(
        cls,
        kind: str,
        names: Iterable[str],
        *,
        aliases: Mapping[str, str] | None = None,
        descriptions: Mapping[str, str] | None = None,
        error: type[Exception] = UnknownNameError,
    ) -> Registry[None]:
        """A registry of names alone (its members None): the choices of a setting whose
        implementations live elsewhere (``implemented_by``), or that need none."""
        return Registry(
            kind, dict.fromkeys(names), aliases=aliases, descriptions=descriptions, error=error
        )

    def implemented_by(
        self, members: Mapping[str, W], *, error: type[Exception] | None = None
    ) -> Registry[W]:
        """A registry of the same kind, names, aliases and descriptions with ``members``,
        one for each name, exactly: the implementations of a registry of names that a
        lower layer (a config) validates against, so the two cannot drift apart (a
        ValueError, at import, names the difference)."""
        if set(members) != set(self._members):
            missing = sorted(set(self._members) - set(members))
            extra = sorted(set(members) - set(self._members))
            raise ValueError(
                f"{self.kind} registry: the members do not match the names "
                f"(missing: {', '.join(missing) or '-'}; not named: {', '.join(extra) or '-'})"
            )
        return Registry(
            self.kind,
            {name: members[name] for name in self._members},
            aliases=self._aliases,
            descriptions=self._descriptions,
            error=self.error if error is None else error,
        )

    # -- adding members ----------------------------------------------------------------
    def register(self, name: str, member: V, *, description: str | None = None) -> V:
        """Add ``member`` under ``name`` (a new name: a ValueError if it is taken)."""
        if name in self:
            raise ValueError(f"{self.kind} {name!r} is registered already")
        self._members[name] = member
        if description:
            self._descriptions[name] = description
        return member

    def add_alias(self, alias: str, name: str) -> None:
        """Accept ``alias`` wherever ``name`` is accepted."""
        if alias in self:
            raise ValueError(f"{self.kind} {alias!r} is registered already")
        if name not in self._members:
            raise ValueError(f"alias {alias!r} of no {self.kind}: {name!r}")
        self._aliases[alias] = name

    # -- looking names up ----------------------------------------------------------------
    def names(self) -> tuple[str, ...]:
        """Every name ``get`` accepts, each entry's aliases right after it."""
        out: list[str] = []
        for name in self._members:
            out.append(name)
            out.extend(a for a, target in self._aliases.items() if target == name)
        return tuple(out)

    def primary_names(self) -> tuple[str, ...]:
        """The entries' own names, no aliases."""
        return tuple(self._members)

    def unknown(self, name: Any) -> str:
        """The line for a name this registry lacks."""
        return unknown_name_message(self.kind, name, self.names())

    def canonical(self, name: Any, *, fold_case: bool = False) -> str:
        """The entry's own name for ``name`` (an alias resolved; with ``fold_case``,
        ``name`` stripped and matched case-insensitively); else ``UnknownNameError``."""
        if isinstance(name, str):
            if name in self._members:
                return name
            if name in self._aliases:
                return self._aliases[name]
            if fold_case:
                wanted = name.strip().lower()
                for known in self.names():
                    if known.lower() == wanted:
                        return self._aliases.get(known, known)
        raise UnknownNameError(self.unknown(name))

    def get(self, name: Any) -> V:
        """The member of ``name`` (or of the name an alias stands for); else the
        registry's ``error``, naming what is known."""
        if isinstance(name, str):
            if name in self._members:
                return self._members[name]
            if name in self._aliases:
                return self._members[self._aliases[name]]
        raise self.error(self.unknown(name))

    def description(self, name: str) -> str | None:
        return self._descriptions.get(self._aliases.get(name, name))

    # -- help texts ----------------------------------------------------------------------
    def spoken(self, last: str | None = "or", names: Sequence[str] | None = None) -> str:
        """The entries for a help text: "a (its description), b (alias c) or d" (``last``
        as in ``spoken_list``); ``names``: only these (in their order)."""
        parts = []
        for name in self.primary_names() if names is None else names:
            extras = [self._descriptions[name]] if name in self._descriptions else []
            aliases = [a for a, target in self._aliases.items() if target == name]
            if aliases:
                extras.append(f"alias {', '.join(aliases)}")
            parts.append(f"{name} ({'; '.join(extras)})" if extras else name)
        return spoken_list(parts, last)

    # -- the read-only mapping -------------------------------------------------------------
    def __getitem__(self, name: str) -> V:
        if name in self._aliases:
            name = self._aliases[name]
        return self._members[name]

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and (name in self._members or name in self._aliases)

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._members) + len(self._aliases)

    def keys(self) -> tuple[str, ...]:
        return self.names()

    def values(self) -> list[V]:
        return [self[name] for name in self.names()]

    def items(self) -> list[tuple[str, V]]:
        return [(name, self[name]) for name in self.names()]

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {list(self.names())})"
