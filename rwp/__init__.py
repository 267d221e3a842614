"""rwp: replication of discrete-time inverse optimal control for a reaction wheel pendulum.

Montoya, Gil-González, Serra, "Discrete-time inverse optimal control for a reaction wheel
pendulum: a passivity-based control approach", Rev. UIS Ingenierías 19(4), 2020.

Data flow: spec (``rwp.spec``) -> runs (``rwp.runs``) -> metrics (``rwp.metrics``)
-> claims (``rwp.claims``) -> report (``rwp.report``).
"""

from rwp.model import Plant

__all__ = ["Plant", "__version__"]
__version__ = "0.1.0"
