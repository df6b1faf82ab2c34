"""What leaves the server for analysis: the export and what explains it.

Owns the CSV/ZIP export of a study (``export``), the codebook that describes every column
(``codebook``) and the scoring of questionnaire answers (``scoring``, reverse-keyed items
included).

May import: ``backend.db``, ``backend.study.participation`` (the flow's statuses and event
kinds), ``backend.study.definitions`` and ``backend.study.errors``; never the web layer or
``administration``.
"""
