"""``python -m sasi_zoo leaderboard``: the paper's Tables I-V and Fig. 4 rebuilt by one command.

``suites`` says which runs each table needs, ``budgets`` how a recipe becomes a run (paper, cpu, smoke),
``runner`` executes the plan (dependencies first, finished runs skipped, resumable), ``report`` and
``plots`` write the tables (markdown beside the paper's numbers, CSV, JSON with provenance) and figures.
"""
