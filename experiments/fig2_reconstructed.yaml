# Fig. 2 in the setup ranked first by the reconstruction search (experiments/search.yaml).
extends: fig2_as_printed.yaml
title: "Fig. 2, reconstructed (found after the fact by the reconstruction search)"
setup: reconstructed
reading: "Rank 1 of results/search/ranked.csv: x1(0), |u| bound, f variant and band value found after the fact, not what the authors ran"
description: >-
  Found after the fact by the reconstruction search, not what the authors ran. The q21 sweep
  of Fig. 2 (Eq. (33), q22 = 12e5) with the initial angle, the saturation bound, the first
  row of f (Eq. (6) or Appendix 1) and the settling-band value of the grid point that
  reproduces the most Fig. 2 and Fig. 3 claims (results/search/ranked.csv, rank 1). The band
  kind is not an override key, so it is fixed here to the kind of that point (absolute, in
  rad); the value comes from the table. See results/search/summary.json for how many claims
  each setup reproduces.
depends_on: [search]
metrics:
  band: {kind: absolute, value: 0.01}
  x2_band: {kind: relative, value: 0.02}
figure: {kind: fig2, title: "Fig. 2, reconstructed (search rank 1, found after the fact)"}
reconstructed_from:
  experiment: search
  rank: 1
  apply:
    x1_0: setup_x1_0_deg
    u_bound: setup_u_bound
    f_variant: setup_f_variant
    band_value: setup_band_value
