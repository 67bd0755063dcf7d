"""What is optimised: the physics of a problem (:mod:`.problem`), the formulations with
their parameters (:mod:`.catalog`) and the canonical program they produce (:mod:`.program`)."""

from eomopt.formulations.catalog import FORMULATIONS, formulation_names, get_formulation

__all__ = ["FORMULATIONS", "formulation_names", "get_formulation"]
