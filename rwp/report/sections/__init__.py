"""The report's sections, one module per section kind, built from the result files as
:mod:`rwp.report.document` blocks (rendered by :mod:`rwp.report.markdown` and
:mod:`rwp.report.html`).

- :mod:`.common`: the loaded inputs and what every kind shares;
- :mod:`.abstract`: the abstract; :mod:`.verdict`: the verdict box; :mod:`.headline`: its
  line for the headline claim;
- :mod:`.article`: the introduction, methods, discussion, limitations, reproducibility;
- :mod:`.published`: one section per published result (its table and figure);
- :mod:`.limits`: the physical limits, beyond the paper;
- :mod:`.matrix`, :mod:`.claims`: which setup reproduces which claim, every claim;
- :mod:`.deviations`, :mod:`.experiments`, :mod:`.provenance`, :mod:`.glossary`;
- :mod:`.build`: the documents assembled from them.
"""

from rwp.report.sections.build import (
    build_claims_document,
    build_experiment_document,
    build_provenance_document,
    build_report,
)
from rwp.report.sections.common import Inputs, experiment_page
from rwp.report.sections.experiments import analysis_section, simulation_section
from rwp.report.sections.matrix import claims_matrix, matrix_sentences

__all__ = [
    "Inputs",
    "analysis_section",
    "build_claims_document",
    "build_experiment_document",
    "build_provenance_document",
    "build_report",
    "claims_matrix",
    "experiment_page",
    "matrix_sentences",
    "simulation_section",
]
