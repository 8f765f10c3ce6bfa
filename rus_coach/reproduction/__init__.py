"""Reproducing the paper's results from training-run folders: Table I (``table``) and the learning curves (``curves``)."""
