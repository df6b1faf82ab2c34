"""The application layer: everything between the HTTP routes and the database.

Five subpackages, each a room of its own, stacked so that each imports only those below it
(an import-linter contract in ``pyproject.toml`` holds the order, and another forbids any
import circle):

* ``administration``: the experimenter's side: sign-in and sessions, accounts, recruitment
  switches, the dashboard's figures.
* ``data``: what leaves the server for analysis: the CSV export, its codebook, questionnaire
  scores.
  (``administration`` and ``data`` are independent of each other.)
* ``participation``: one participant's way through a study: entry and assignment, the page
  flow, the game service that plays a turn, replays of stored rounds, recruitment state.
* ``decisions``: the robot's answers: the decision request and its computation, the worker
  pool or Celery workers that run it, and how many participants they can serve on time.
* ``definitions``: what a study is, as its files say: config models and loading, rules,
  instruments, counterbalancing, the page plan, stored config versions.

``errors`` (the application's error hierarchy, mapped to HTTP once in ``backend/api/errors.py``)
sits beside them and is imported by all.
"""
