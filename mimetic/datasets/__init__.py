"""Labelled motion sequences and the file formats of the symbol level.

:mod:`.dataset` holds :class:`~mimetic.datasets.dataset.SequenceDataset` and the loader
registry, :mod:`.beh` the mimesis-model ``.beh`` reader, :mod:`.quirks` the record of data
oddities a reader noticed. Datasets that need retargeting (motion capture of people) register
their loaders from :mod:`mimetic_robot.datasets`, which builds on this room.
"""
