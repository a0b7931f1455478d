"""
Against the classics on a small n
=================================

``navservo.compare`` runs navservo's law, the paper's, IBVS with three choices of the interaction
matrix and PBVS in one compiled camera loop, from the same seeded starts, under perturbations.
This example uses 40 starts and three perturbations so that it runs in seconds; the
documentation's comparison page shows the full table of ``navservo compare --n 2000``.
"""

import navservo as nv
from navservo import compare, plots

ctrl = nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0))
laws = ["nf", "nf-paper", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs"]
cmp = compare.compare(ctrl, 40, laws=laws, perturbations=["none", "30 Hz", "focal +30%"],
                      plants=["first-order"], time_limit=150.0, progress=False)
for row in cmp.table():
    print(f"{row['controller']:>13} {row['perturbation']:>11}: "
          f"{100 * row['success_rate']:5.1f} % converged, median {row['median_time']:.3g} s")

# %%
# Success rate of every law under every perturbation (colour: the failure rate on a log scale).
fig = plots.success_plot(cmp)
