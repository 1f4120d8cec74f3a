"""The paper's symbol level (proto-symbols and the proto-symbol space).

Left-to-right HMMs and their batched bank (:mod:`.hmm`, :mod:`.hmm_bank`; forward-backward
kernels in :mod:`.hmm_passes`, initialisation in :mod:`.hmm_init`, input checks in
:mod:`.checks`), the Kullback-Leibler pseudo-distance (:mod:`.distance`), classical MDS
(:mod:`.mds`), the space (:mod:`.space`), stepwise moving recognition and sparseness
compensation (:mod:`.recognition`, paper Eq. 1-5) and generation by triple averaging and
likelihood-weighted mixing (:mod:`.generation`, Eq. 6-7, Appendix B).

This room knows nothing of robots, controllers or files of motion capture: it imports numpy,
scipy and :mod:`mimetic.errors` only (``tests/test_layout.py`` keeps it so). The interaction
level (:mod:`mimetic.interaction`) builds on it with the same code.
"""
