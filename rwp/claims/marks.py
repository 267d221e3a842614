"""The robustness marks of the claims table, from the verdicts under perturbation.

The ``verdict_robustness`` analysis (:mod:`rwp.claims.robustness`) writes one row per claim x
experiment x perturbation (table :data:`TABLE`); ``rwp check`` turns it into three columns
of ``claims.csv`` with :func:`robustness_columns`. The perturbations come in two families
(column ``family`` of the table, :data:`FAMILIES`):

``arbitrary``
    Choices the replication made where the paper is silent (the band, its kind, the
    continuous reference, N, a reconstructed angle): ``robustness`` and ``flipped_by``.
``printed``
    The paper's own printed parameters changed (Ts/2, Ts/10): ``printed_ts_sensitive``,
    kept apart because a verdict that hangs on a printed value is a finding about the
    paper, not about this replication.
``reading``
    Another reading of the paper (the comparators' gain scaling 1/(Ts b) against ref. [8]'s
    1/b): not a printed parameter, so in neither mark; its verdicts stay in the table
    (the readings are setups of their own in the report).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

#: The table the analysis writes and ``rwp check`` reads.
TABLE = "verdicts"
#: The analysis name in the registry.
ANALYSIS = "verdict_robustness"
#: The perturbation families (see the module docs).
FAMILIES = ("arbitrary", "printed", "reading")


def robustness_columns(
    base: pd.DataFrame, perturbed: pd.DataFrame, order: Sequence[str]
) -> pd.DataFrame:
    """``robustness``, ``flipped_by`` and ``printed_ts_sensitive`` for each row of ``base``.

    Arbitrary family: a row is ``fragile`` where a perturbation gives another verdict
    (``not applicable`` included), ``robust`` where every one assessed gives the same, and
    empty where none was assessed (no perturbed row, or a ``not applicable`` base row);
    ``flipped_by`` lists the flipping perturbations in the declaration ``order``. Printed
    family: ``printed_ts_sensitive`` is ``True`` where one flips the verdict, ``False``
    where none does, empty where none was assessed. A table without a ``family`` column is
    all arbitrary.
    """
    key = ["claim_id", "setup", "experiment"]
    rank = {name: i for i, name in enumerate(order)}
    family = (
        perturbed["family"].astype(str)
        if "family" in perturbed.columns
        else pd.Series("arbitrary", index=perturbed.index)
    )
    groups = {
        name: dict(iter(perturbed[family == name].groupby(key, sort=False))) for name in FAMILIES
    }
    robustness, flipped, printed = [], [], []
    for row in base.itertuples(index=False):
        k = (row.claim_id, row.setup, row.experiment)
        applicable = row.verdict != "not applicable"
        g = groups["arbitrary"].get(k)
        if g is None or not applicable:
            robustness.append("")
            flipped.append("")
        else:
            names = sorted(
                set(g.loc[g["verdict"] != row.verdict, "perturbation"]),
                key=lambda n: rank.get(n, math.inf),
            )
            robustness.append("fragile" if names else "robust")
            flipped.append(";".join(names))
        p = groups["printed"].get(k)
        if p is None or not applicable:
            printed.append("")
        else:
            printed.append(str(bool((p["verdict"] != row.verdict).any())))
    return pd.DataFrame(
        {"robustness": robustness, "flipped_by": flipped, "printed_ts_sensitive": printed},
        index=base.index,
    )
