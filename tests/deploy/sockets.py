"""Which server process holds which TCP connection (from /proc), to tell uvicorn's worker
processes apart from the outside."""

from __future__ import annotations

import os
import re
from pathlib import Path

ESTABLISHED = "01"


def _connections(port: int) -> list[tuple[int, str]]:
    """(remote port, socket inode) of every established server-side connection on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local_port = int(fields[1].rsplit(":", 1)[1], 16)
            if local_port == port and fields[3] == ESTABLISHED:
                found.append((int(fields[2].rsplit(":", 1)[1], 16), fields[9]))
    return found


def established_sockets(port: int) -> set[str]:
    """Socket inodes of server-side connections on ``port``."""
    return {inode for _, inode in _connections(port)}


def sockets_of(pid: int) -> set[str]:
    """Socket inodes among the open files of process ``pid``."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:  # closed meanwhile
            continue
        match = re.fullmatch(r"socket:\[(\d+)\]", target)
        if match:
            inodes.add(match.group(1))
    return inodes


def process_serving(port: int, client_port: int, candidates: set[int]) -> int | None:
    """Which of ``candidates`` holds the server side of the connection from ``client_port``."""
    inodes = {inode for remote, inode in _connections(port) if remote == client_port}
    owners = [pid for pid in candidates if sockets_of(pid) & inodes]
    return owners[0] if len(owners) == 1 else None
