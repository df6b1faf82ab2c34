#!/bin/sh
# Production without Docker: check the settings, migrate once, then start N uvicorn worker
# processes behind a reverse proxy. Settings come from the environment, or from the file
# named by STUDY_ENV_FILE (default ./.env), which is read first when it exists.
# docs/deployment.md explains every setting; .env.example lists them.
set -eu

cd "$(dirname "$0")/.."

env_file="${STUDY_ENV_FILE:-.env}"
if [ -f "$env_file" ]; then
    # exported so the server's own settings see what this check saw
    case "$env_file" in /*) ;; *) env_file="./$env_file" ;; esac
    set -a
    . "$env_file"
    set +a
fi

problems=""
problem() { problems="${problems}  - $1
"; }

[ "${STUDY_ENVIRONMENT:-}" = "production" ] ||
    problem "STUDY_ENVIRONMENT must be 'production' (is '${STUDY_ENVIRONMENT:-}'); for development use 'make run'"
[ -n "${STUDY_DATABASE_URL:-}" ] ||
    problem "STUDY_DATABASE_URL is not set (e.g. postgresql://study@127.0.0.1:5432/study)"
[ -n "${STUDY_ADMIN_ACCOUNTS:-}" ] ||
    problem "STUDY_ADMIN_ACCOUNTS is empty (make an entry with: python -m backend create-admin alice)"
case "${STUDY_COOKIE_SECURE:-}" in
    true|True|TRUE|1) ;;
    *) problem "STUDY_COOKIE_SECURE must be true (serve over HTTPS through the reverse proxy)" ;;
esac
workers="${STUDY_WEB_WORKERS:-2}"
case "$workers" in
    ''|*[!0-9]*|0) problem "STUDY_WEB_WORKERS must be a whole number >= 1 (is '$workers')" ;;
esac

if [ -n "$problems" ]; then
    printf 'run-production.sh: refusing to start:\n%s' "$problems" >&2
    exit 2
fi

if [ -n "${PYTHON:-}" ]; then
    python="$PYTHON"
elif [ -x .venv/bin/python ]; then
    python=.venv/bin/python
else
    python=python3
fi

# the server's own checks (accounts, cookies, every study file) once, here: with several
# workers uvicorn would restart a worker that fails at start-up forever instead of stopping
preflight='
import sys
from backend.settings import Settings
from backend.study.administration.service import AdminPolicy
from backend.study.errors import StudyError
try:
    AdminPolicy.from_settings(Settings())
except StudyError as error:
    sys.exit(error.message)
'
if ! "$python" -c "$preflight" ||
   ! "$python" -m backend validate-config >/dev/null; then
    echo "run-production.sh: refusing to start: the settings above are not usable" >&2
    exit 2
fi

echo "run-production.sh: migrating the database (alembic upgrade head)"
"$python" -m alembic -c alembic.ini upgrade head

echo "run-production.sh: starting $workers workers on ${STUDY_HOST:-127.0.0.1}:${STUDY_PORT:-8000}"
# exec: the process manager (systemd) signals uvicorn itself, which stops its workers cleanly
exec "$python" -m backend serve \
    --host "${STUDY_HOST:-127.0.0.1}" --port "${STUDY_PORT:-8000}" --workers "$workers" \
    --proxy-headers --forwarded-allow-ips "${STUDY_FORWARDED_ALLOW_IPS:-127.0.0.1}"
