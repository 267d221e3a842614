"""Control laws of the paper, and a baseline, in a registry keyed by name.

Importing this package registers: ``ioc`` (Eq. (33)), ``ioc_general`` (Eqs. (8)-(11)),
``lyapunov`` (Eq. (34)), ``idapbc`` (Eq. (35)), ``lqr`` (baseline) and ``swing_ioc``
(swing-up, then Eq. (33); beyond the paper).
"""

from rwp.controllers import comparators, ioc, lqr, swing  # noqa: F401  (registration)
from rwp.controllers.registry import ControllerDef, get, names
from rwp.controllers.saturation import saturate

__all__ = ["ControllerDef", "get", "names", "saturate"]
