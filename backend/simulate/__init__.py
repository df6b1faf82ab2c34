"""Simulation experiments (paper: "Simulation Experiments" and "Computational Analysis").

Not a pure package: it reads and writes result files and runs a process pool. The command line
is ``python -m backend.simulate`` (see ``__main__``); ``experiments`` defines what is run,
``runner`` runs it resumably and ``report`` turns the results into tables and figures.
"""
