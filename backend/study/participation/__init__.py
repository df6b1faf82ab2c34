"""One participant's way through a study, as the routes drive it.

Owns entry, assignment to a counterbalance cell and the page flow (``flow``), playing one turn
of a round and writing it (``game``), replaying a stored round move by move (``replay``) and
whether the study takes newcomers (``recruitment``, the admin's switches over the file's).

May import: ``backend.db`` (repositories and models), the pure core (``backend.domain``,
``backend.policies``, ...), ``backend.study.decisions``, ``backend.study.definitions`` and
``backend.study.errors``; never the web layer, ``data`` or ``administration``.
"""
