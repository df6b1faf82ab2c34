"""The experimenter's side of the server.

Owns sign-in with a database-kept rate limit, sessions and CSRF tokens, the recruitment and
pilot switches, the participant listings and study summaries (``service``), the admin accounts
and their password hashes (``accounts``) and the dashboard's figures on the robots' answers
(``monitoring``).

May import: ``backend.db``, ``backend.settings``, ``backend.study.participation``,
``backend.study.decisions``, ``backend.study.definitions`` and ``backend.study.errors``; never
the web layer or ``data``.
"""
