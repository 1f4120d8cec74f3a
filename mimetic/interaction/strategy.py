"""Interaction strategies: from the recognised state of the interaction to the meta
generation input (paper section II: "the generation input of the meta proto-symbol space
implies the control strategy for the interaction").

Every strategy maps the meta recognition ``y(t)`` (a :class:`Recognition` in the meta space)
to the point of the meta space whose pattern the robot generates:

- :class:`ShortCircuit` (default, paper Fig. 2(2)-(3), the "naturally drifting
  interaction"): the recognised point itself, ``y(t)``, is the generation input;
- :class:`Counter` (a designed strategy): the coordinates of a chosen meta symbol for the
  most likely recognised one (``mapping``: recognised -> chosen; a symbol not in the mapping
  maps to itself), i.e. always answer the recognised attack with the designed exchange;
- :class:`Hold`: always one meta symbol (e.g. the idle interaction): the baseline robot that
  only holds its guard.

:func:`make_strategy` builds one from its name (the ``strategy:`` key of scenario YAML).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np

from mimetic.errors import ConfigError
from mimetic.symbols.recognition import Recognition
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["Strategy", "ShortCircuit", "Counter", "Hold", "STRATEGIES", "make_strategy"]


class Strategy(Protocol):
    """Maps the meta recognition to the meta generation input."""

    name: str

    def meta_input(self, recognised: Recognition, space: ProtoSymbolSpace) -> np.ndarray:
        """Point ``(k,)`` of the meta space to generate from."""
        ...


class ShortCircuit:
    """``y(t)`` is the meta generation input (the recognition output, short-circuited)."""

    name = "short_circuit"

    def meta_input(self, recognised: Recognition, space: ProtoSymbolSpace) -> np.ndarray:
        """The recognised point itself."""
        return recognised.point


class Counter:
    """Answer the most likely recognised meta symbol with a chosen one (designed)."""

    name = "counter"

    def __init__(self, mapping: Mapping[str, str] | None = None) -> None:
        self.mapping = dict(mapping or {})

    def meta_input(self, recognised: Recognition, space: ProtoSymbolSpace) -> np.ndarray:
        """Coordinates of ``mapping[best]`` (or of ``best``)."""
        best = space.names[recognised.best]
        return space.coords[space.index(self.mapping.get(best, best))]


class Hold:
    """Always generate from one meta symbol (``symbol``), whatever is recognised."""

    name = "hold"

    def __init__(self, symbol: str) -> None:
        self.symbol = symbol

    def meta_input(self, recognised: Recognition, space: ProtoSymbolSpace) -> np.ndarray:
        """Coordinates of ``symbol``."""
        return space.coords[space.index(self.symbol)]


STRATEGIES = ("short_circuit", "counter", "hold")


def make_strategy(name: str, *, hold_symbol: str = "idle",
                  mapping: Mapping[str, str] | None = None) -> Strategy:
    """Strategy by name (``short_circuit``, ``counter`` or ``hold``)."""
    if name == "short_circuit":
        return ShortCircuit()
    if name == "counter":
        return Counter(mapping)
    if name == "hold":
        return Hold(hold_symbol)
    raise ConfigError(f"unknown strategy {name!r}: expected one of {', '.join(STRATEGIES)}",
                      field="strategy")
