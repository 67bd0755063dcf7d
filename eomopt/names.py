"""The names every layer shares: the six extraocular muscles in eomopt's canonical order.

At the bottom of the layers (imports nothing), so that the table declarations
(:mod:`eomopt.tables`) name their per-muscle columns without importing the model;
:mod:`eomopt.model.muscles` re-exports them with the conversions between orders.
"""

#: The canonical order, Table 2 of Kim, Imran & Yi (2020): lateral, medial, superior and
#: inferior rectus, superior and inferior oblique.
MUSCLES: tuple[str, ...] = ("LR", "MR", "SR", "IR", "SO", "IO")
N_MUSCLES = len(MUSCLES)
