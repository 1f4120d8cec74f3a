"""Labelled motion sequences and the file formats of the symbol level.

:mod:`.dataset` holds :class:`~mimetic.datasets.dataset.SequenceDataset` and the built-in
folder loaders, :mod:`.registry` the loader registry behind ``load_dataset``, :mod:`.beh` the
mimesis-model ``.beh`` reader, :mod:`.quirks` the record of data oddities a reader noticed.
Datasets that need retargeting (motion capture of people) register their loaders from
:mod:`mimetic_robot.datasets`, which builds on this room.
"""

# The built-in loaders register themselves when .dataset is imported: importing it here keeps
# them registered for a caller that imports only .registry.
from mimetic.datasets import dataset as _dataset  # noqa: F401
