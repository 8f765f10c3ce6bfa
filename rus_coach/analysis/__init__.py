"""Reading and summarising training-run records (``python -m rus_coach.train`` folders, or packed records).

``records`` is the one reader of a run folder and of a packed record, ``pack`` packs a recorded comparison's run
folders into a handful of files (and unpacks them); ``table`` builds the paper's Table I, ``curves`` the
learning-curve figure, ``summary`` the per-run pilot figures and ``compare`` the coached-vs-uncoached
statistics (seeds as the unit) from what ``records`` reads.
"""
