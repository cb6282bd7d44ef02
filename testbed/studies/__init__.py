"""Studies made of many runs: sweeps, tracker comparisons, the localization study, the
paper's reproduction."""
