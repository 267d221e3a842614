# The replication: the experiments whose results form the report and that `rwp check` (the
# claims gate) covers. Only the experiments listed here are run by `rwp reproduce`, judged
# against the paper's claims and shown in results/REPORT.md; any other folder in results/
# (a deleted spec, a run of another spec with `--out results`) is left out of both.
# A spec of your own belongs outside this folder (`rwp run my.yaml` writes to runs/my/),
# with `setup: exploration`; add a spec here only to make it part of the replication.
replication:
  - appendix
  - fig2_as_printed
  - fig2_appendix_f
  - fig2_bound85
  - fig2_unsaturated
  - fig2_x0_7p6deg
  - fig2_x0_ref8
  - fig2_reconstructed
  - fig3_as_printed
  - fig3_appendix_f
  - fig3_bound85
  - fig3_scaling_ref8
  - fig3_unsaturated
  - fig3_x0_7p6deg
  - fig3_x0_ref8
  - fig3_reconstructed
  - search
  - theory
  - ts_study
  - roa
  - gain_optimisation
  - robustness
  - limits
  - verdict_robustness
