"""The dataset loader registry: which reader :func:`load_dataset` uses for a path.

A loader is a ``(name, predicate, loader)`` entry: ``predicate(path)`` is a cheap test (suffix,
folder layout), ``loader(path, **options)`` reads the path into a
:class:`~mimetic.datasets.dataset.SequenceDataset`. :func:`load_dataset` dispatches a path to the
first registered loader whose predicate accepts it; other formats plug in with one call to
:func:`register_loader`.

The built-in loaders (``class-folders``, ``beh-flat``) are registered by
:mod:`mimetic.datasets.dataset`, which the package imports, so they are always there; the
motion-capture kinds are registered by :mod:`mimetic_robot.datasets` when it is imported.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from mimetic.errors import DataFormatError, DataNotFoundError

if TYPE_CHECKING:  # pragma: no cover
    from mimetic.datasets.dataset import SequenceDataset

__all__ = [
    "load_dataset",
    "register_loader",
    "registered_loaders",
    "loader_for",
    "unregister_loader",
]

Predicate = Callable[[Path], bool]
Loader = Callable[[Path], "SequenceDataset"]
_LOADERS: list[tuple[str, Predicate, Loader]] = []


def register_loader(name: str, predicate: Predicate, loader: Loader, *,
                    first: bool = False) -> None:
    """Register a dataset loader: ``loader(path)`` is used when ``predicate(path)`` is true.

    Args:
        name: unique loader name (shown in errors); re-registering a name replaces it.
        predicate: cheap test of a path (suffix, folder layout); must not raise.
        loader: reads the path into a :class:`~mimetic.datasets.dataset.SequenceDataset`.
        first: try this loader before the ones already registered.
    """
    _LOADERS[:] = [entry for entry in _LOADERS if entry[0] != name]
    entry = (name, predicate, loader)
    if first:
        _LOADERS.insert(0, entry)
    else:
        _LOADERS.append(entry)


def unregister_loader(name: str) -> None:
    """Remove the loader ``name`` (no error if it is not registered)."""
    _LOADERS[:] = [entry for entry in _LOADERS if entry[0] != name]


def registered_loaders() -> tuple[str, ...]:
    """Names of the registered loaders, in the order they are tried."""
    return tuple(name for name, _, _ in _LOADERS)


def loader_for(path: str | Path) -> str | None:
    """Name of the registered loader :func:`load_dataset` would use for ``path`` (or None)."""
    p = Path(path)
    for name, predicate, _loader in _LOADERS:
        if predicate(p):
            return name
    return None


def _accepted_options(loader: Loader, options: Mapping[str, object]) -> dict[str, object]:
    """The entries of ``options`` that ``loader`` takes as keyword arguments."""
    if not options:
        return {}
    try:
        params = inspect.signature(loader).parameters
    except (TypeError, ValueError):
        return {}
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return dict(options)
    return {k: v for k, v in options.items() if k in params and k != "path"}


def load_dataset(path: str | Path, **options: object) -> SequenceDataset:
    """Load ``path`` with the first registered loader that accepts it.

    Args:
        path: dataset file or folder.
        **options: loader options (e.g. ``cache=False``, ``roles="split"``,
            ``min_frames=6`` of the :mod:`mimetic_robot.datasets` loaders); each loader gets the
            ones its signature takes, the others are ignored (they concern other kinds).

    Raises:
        DataNotFoundError: ``path`` does not exist.
        DataFormatError: no loader accepts it (the message lists the loaders).
    """
    p = Path(path)
    if not p.exists():
        raise DataNotFoundError(f"{p}: no such file or folder")
    for _name, predicate, loader in _LOADERS:
        if predicate(p):
            return loader(p, **_accepted_options(loader, options))
    raise DataFormatError("no dataset loader accepts this path; registered loaders: "
                          + ", ".join(registered_loaders()), path=p)
