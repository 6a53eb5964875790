"""Studies: many sessions over a design, each study kind's analysis, findings and figures, sweeps and the cluster."""
