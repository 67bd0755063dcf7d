"""The catalogue of formulations: one explicit mapping from name to class.

>>> get_formulation("l1", weights=[1, 1000, 1, 1, 1, 1])     # doctest: +SKIP
L1(weights=[1.0, 1000.0, 1.0, 1.0, 1.0, 1.0])
>>> get_formulation("elastic")
Elastic(rho=0.001)
"""

from __future__ import annotations

from eomopt.errors import FormulationError
from eomopt.formulations.base import Formulation
from eomopt.formulations.closed_form import Pinv, PinvAugmented
from eomopt.formulations.convex import L1, L2, Activation, Elastic, Nnls
from eomopt.formulations.mixed_integer import Cardinality, FewestMuscles
from eomopt.formulations.physiological import Physiological, PhysiologicalTonic

#: Every formulation, by name, in the order tables and reports list them.
FORMULATIONS: dict[str, type[Formulation]] = {
    cls.name: cls for cls in (Pinv, PinvAugmented, L2, Activation, L1, Elastic, Nnls, Cardinality, FewestMuscles,
                                Physiological, PhysiologicalTonic)
}


def get_formulation(name, **params) -> Formulation:
    """A formulation by name (``"l1"``) with parameters, or a Formulation object (with ``params`` changed).

    Raises:
        FormulationError: an unknown name (the message lists the known ones) or a bad parameter.
    """
    if isinstance(name, Formulation):
        return name.with_params(**params) if params else name
    key = str(name).strip().lower()
    if key not in FORMULATIONS:
        raise FormulationError(f"unknown formulation '{name}'; expected one of {', '.join(FORMULATIONS)}")
    return FORMULATIONS[key](**params)


def formulation_names() -> list[str]:
    """Names of all formulations, in catalogue order."""
    return list(FORMULATIONS)
