"""Progress bars for long work, quiet on request.

:func:`progress` wraps :class:`tqdm.tqdm` (on standard error). A bar is drawn only when
standard error is a terminal (tqdm's ``disable=None``), so logs, pipes and CI output carry no
carriage-return noise, and never when quiet: ``mimetic -q ...`` calls :func:`set_quiet`, and
the environment variable ``MIMETIC_QUIET=1`` does the same for scripts and child processes.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import Any, TypeVar

from tqdm import tqdm

__all__ = ["QUIET_ENV", "is_quiet", "progress", "set_quiet"]

QUIET_ENV = "MIMETIC_QUIET"

T = TypeVar("T")


def set_quiet(quiet: bool = True) -> None:
    """Silence (or re-enable) every progress bar of this process and of its children."""
    if quiet:
        os.environ[QUIET_ENV] = "1"
    else:
        os.environ.pop(QUIET_ENV, None)


def is_quiet() -> bool:
    """True when progress bars are silenced (``-q`` or ``MIMETIC_QUIET=1``)."""
    return os.environ.get(QUIET_ENV, "").strip() not in ("", "0")


def progress(iterable: Iterable[T] | None = None, *, desc: str, total: float | None = None,
             unit: str = "it", **kwargs: Any) -> tqdm:
    """A progress bar over ``iterable`` (or a manual one: ``total`` and ``.update(n)``).

    ``desc`` says what is being done (e.g. ``"eval symbols: folds"``); ``unit`` names what
    is counted (``"fold"``, ``"s"`` of simulated time, ``"file"``).
    """
    return tqdm(iterable, desc=desc, total=total, unit=unit, leave=False,
                disable=True if is_quiet() else None, **kwargs)
