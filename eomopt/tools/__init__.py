"""Tools: orchestrators that run the layers below end to end (``eomopt reproduce``).

They sit above ``paper`` and ``report`` and below the command line (the package docstring's
layers): a tool may import any analysis, report or paper module; nothing below imports a tool.
"""

#: The steps of ``eomopt reproduce`` (:func:`eomopt.tools.reproduce.reproduce`), in order; here so
#: that the command line can list them without importing the analyses.
REPRODUCE_STEPS = ("paper", "simulations", "opensim", "physiology", "studies")
