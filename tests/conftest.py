"""Shared test settings: ``ROOT`` is the project checkout (configs/, benchmarks/, tests/data/)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


# --- a real PostgreSQL 15 server for the tune/sweep storage tests ---------------------------------
import contextlib  # noqa: E402
import os  # noqa: E402
import shutil  # noqa: E402
import socket  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402

import pytest  # noqa: E402

PG_BIN = Path("/usr/lib/postgresql/15/bin")


def _free_port() -> int:
    with contextlib.closing(socket.socket()) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def postgres_url():
    """A PostgreSQL 15 server in a temporary directory on 127.0.0.1 (a free port), with the
    database ``predef``: yields ``postgresql+psycopg://postgres@127.0.0.1:PORT/predef`` and stops
    the server after the session. Run as the ``postgres`` user when the tests run as root
    (initdb refuses root); the data directory is owned by that user."""
    if not (PG_BIN / "initdb").is_file():
        pytest.skip(f"PostgreSQL 15 binaries not found in {PG_BIN}")
    as_root = os.geteuid() == 0
    tmp = Path(tempfile.mkdtemp(prefix="predef-pg-", dir="/tmp"))
    data, log, port = tmp / "data", tmp / "server.log", _free_port()
    if as_root:
        import pwd

        pw = pwd.getpwnam("postgres")
        os.chown(tmp, pw.pw_uid, pw.pw_gid)

    def run(*cmd: str) -> None:
        line = " ".join(str(c) for c in cmd)
        full = ["runuser", "-u", "postgres", "--", *cmd] if as_root else list(cmd)
        res = subprocess.run(full, capture_output=True, text=True, timeout=120)
        if res.returncode != 0:
            raise RuntimeError(f"{line} failed ({res.returncode}): {res.stdout}{res.stderr}")

    run(str(PG_BIN / "initdb"), "-D", str(data), "-U", "postgres", "--auth=trust", "-E", "UTF8")
    run(str(PG_BIN / "pg_ctl"), "-D", str(data), "-l", str(log), "-w", "-t", "60", "-o",
        f"-h 127.0.0.1 -p {port} -k {tmp} -c fsync=off -c max_connections=100", "start")
    try:
        run(str(PG_BIN / "createdb"), "-h", "127.0.0.1", "-p", str(port), "-U", "postgres", "predef")
        yield f"postgresql+psycopg://postgres@127.0.0.1:{port}/predef"
    finally:
        with contextlib.suppress(Exception):
            run(str(PG_BIN / "pg_ctl"), "-D", str(data), "-m", "fast", "-w", "stop")
        shutil.rmtree(tmp, ignore_errors=True)
