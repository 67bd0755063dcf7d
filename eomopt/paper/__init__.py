"""The paper's argument checked against the model (Kim, Imran & Yi, IEEE Access 2020)."""

#: The steps of ``eomopt reproduce`` (:func:`eomopt.paper.reproduce.reproduce`), in order; here so
#: that the command line can list them without importing the analyses.
REPRODUCE_STEPS = ("paper", "simulations", "opensim", "physiology", "studies")
