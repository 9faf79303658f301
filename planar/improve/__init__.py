"""Post-optimisation of planar triangulations (Section 6 of the paper): local moves that keep every guarantee."""
