"""Fixed-time stable systems of the papers' theorems and their settling-time bounds.

One module per paper (:mod:`~fixedtime.bounds.space_manipulator`,
:mod:`~fixedtime.bounds.arm`, :mod:`~fixedtime.bounds.uvms`,
:mod:`~fixedtime.bounds.quadrotor`) over :mod:`~fixedtime.bounds.base` (the common class
:class:`FixedTimeSystem`, shared closed forms and checks, and the registry by name that
``fixedtime bound`` lists). Importing the package registers every system in
:data:`SYSTEMS`, in the order of the modules below.
"""

from __future__ import annotations

# The import order is the order of SYSTEMS (``fixedtime bound --list``): papers as listed.
# isort: off
from fixedtime.bounds.base import (
    SYSTEMS,
    FixedTimeSystem,
    InvariantRay,
    hyp2f1_1_a_ap1,
    lemma1_factor,
    make_system,
    register,
    vector_norm,
)
from fixedtime.bounds.space_manipulator import (
    SmFTSS1,
    SmFTSS2,
    SmObserver,
    SmReaching,
    SmSliding,
    SmTheorem1,
    gain_n,
    lambda_exponent,
    lambda_from_switch,
    sigma_exponent,
    sigma_from_switch,
    switch_sgn,
    theorem1_bound,
)
from fixedtime.bounds.arm import ArmLemma1, ArmT1, ArmT2, arm_inertia_eig_extremes, arm_phi
from fixedtime.bounds.uvms import UvmsLemma1, UvmsReaching
from fixedtime.bounds.quadrotor import QuadrotorLemma1
# isort: on

__all__ = [
    "SYSTEMS",
    "ArmLemma1",
    "ArmT1",
    "ArmT2",
    "FixedTimeSystem",
    "InvariantRay",
    "QuadrotorLemma1",
    "SmFTSS1",
    "SmFTSS2",
    "SmObserver",
    "SmReaching",
    "SmSliding",
    "SmTheorem1",
    "UvmsLemma1",
    "UvmsReaching",
    "arm_inertia_eig_extremes",
    "arm_phi",
    "gain_n",
    "hyp2f1_1_a_ap1",
    "lambda_exponent",
    "lambda_from_switch",
    "lemma1_factor",
    "make_system",
    "register",
    "sigma_exponent",
    "sigma_from_switch",
    "switch_sgn",
    "theorem1_bound",
    "vector_norm",
]
