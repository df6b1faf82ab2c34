"""What the operations commands share: the parser's framing and the database they act on."""

from __future__ import annotations

import argparse
from collections.abc import Sequence


def command_parser(name: str, description: str | None,
                   examples: Sequence[str]) -> argparse.ArgumentParser:
    """``python -m backend <name>``'s parser with its examples and ``--database-url``."""
    parser = argparse.ArgumentParser(
        prog=f"python -m backend {name}", description=description,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n" + "\n".join(f"  {example}" for example in examples))
    parser.add_argument("--database-url", help="default: STUDY_DATABASE_URL (the settings)")
    return parser


def database_url(args: argparse.Namespace) -> str:
    """``--database-url`` if given, else the server's own setting."""
    from backend.settings import Settings  # read only when a command runs

    return str(args.database_url or Settings().database_url)
