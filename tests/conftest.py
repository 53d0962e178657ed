"""Shared fixtures: ``tiny`` (the smallest train settings the smoke runs use),
``postgres_url`` (a real PostgreSQL server) and ``postgres_server`` (one a test module may
stop, start and restart). The project checkout is
``agents.paths.PROJECT_ROOT``; tests import nothing from other test modules."""

from pathlib import Path


class TinyTrain:
    """Tiny, fast train overrides for the smoke runs: 1 s episodes, 8x8 networks, short warm-ups.

    ``tiny(algo, **extra)`` is ``{**tiny.common, **tiny.algo[algo], **extra}``; ``tiny.steps[algo]``
    is the smallest budget that gets past each algorithm's warm-up.
    """

    common = {
        "env_overrides": {"t_final": 1.0, "predefined_time": 0.5},
        "eval_env_overrides": {"t_final": 1.0},
        "eval.freq": 100,
        "eval.n_episodes": 1,
        "checkpoint_freq": 200,
        "residual.warmup_steps": 50,
    }
    algo = {
        "ppo": {"n_envs": 4, "hyperparams.n_steps": 64, "hyperparams.batch_size": 32,
                "hyperparams.n_epochs": 2, "hyperparams.policy_kwargs.net_arch": [8, 8]},
        "sac": {"hyperparams.learning_starts": 50, "hyperparams.batch_size": 32,
                "hyperparams.buffer_size": 1000, "hyperparams.policy_kwargs.net_arch": [8, 8],
                "residual.hyperparams.learning_starts": 20},
        "td3": {"hyperparams.learning_starts": 50, "hyperparams.batch_size": 32,
                "hyperparams.buffer_size": 1000, "hyperparams.policy_kwargs.net_arch": [8, 8],
                "residual.hyperparams.learning_starts": 20},
    }
    steps = {"ppo": 256, "sac": 200, "td3": 200}

    def __call__(self, algo: str, **extra) -> dict:
        return {**self.common, **self.algo[algo], **extra}


# --- a real PostgreSQL 15 server for the tune/sweep storage tests ---------------------------------
import contextlib  # noqa: E402
import os  # noqa: E402
import shutil  # noqa: E402
import socket  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402

import pytest  # noqa: E402

PG_BIN = Path("/usr/lib/postgresql/15/bin")


@pytest.fixture(scope="session")
def tiny() -> TinyTrain:
    """The tiny train settings (:class:`TinyTrain`)."""
    return TinyTrain()


def _free_port() -> int:
    with contextlib.closing(socket.socket()) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class PostgresServer:
    """A PostgreSQL 15 server in a temporary directory on 127.0.0.1 (a free port), with the
    database ``predef``; :meth:`stop`, :meth:`start` and :meth:`restart` inject outages.

    Run as the ``postgres`` user when the tests run as root (initdb refuses root); the data
    directory is owned by that user. ``password``: TCP logins need it (scram-sha-256), else
    any login is trusted. Call :func:`pytest.skip` where the binaries are missing.
    """

    def __init__(self, password: str | None = None):
        if not (PG_BIN / "initdb").is_file():
            pytest.skip(f"PostgreSQL 15 binaries not found in {PG_BIN}")
        self.as_root = os.geteuid() == 0
        self.tmp = Path(tempfile.mkdtemp(prefix="predef-pg-", dir="/tmp"))
        self.data, self.log, self.port = self.tmp / "data", self.tmp / "server.log", _free_port()
        self.password = password
        if self.as_root:
            import pwd

            pw = pwd.getpwnam("postgres")
            os.chown(self.tmp, pw.pw_uid, pw.pw_gid)
        auth = ["--auth=trust"]
        if password is not None:
            (self.tmp / "pw").write_text(password + "\n")
            if self.as_root:
                os.chown(self.tmp / "pw", pw.pw_uid, pw.pw_gid)
            auth = ["--auth-local=trust", "--auth-host=scram-sha-256", f"--pwfile={self.tmp / 'pw'}"]
        self._run(str(PG_BIN / "initdb"), "-D", str(self.data), "-U", "postgres", *auth, "-E", "UTF8")
        self.start()
        try:
            self._run(str(PG_BIN / "createdb"), "-h", str(self.tmp), "-p", str(self.port), "-U",
                      "postgres", "predef")
        except BaseException:
            self.close()
            raise

    def url(self, password: str | None = None) -> str:
        """``postgresql+psycopg://postgres[:PASSWORD]@127.0.0.1:PORT/predef`` (default: the
        server's password)."""
        pw = self.password if password is None else password
        return f"postgresql+psycopg://postgres{':' + pw if pw else ''}@127.0.0.1:{self.port}/predef"

    def _run(self, *cmd: str) -> None:
        line = " ".join(str(c) for c in cmd)
        full = ["runuser", "-u", "postgres", "--", *cmd] if self.as_root else list(cmd)
        res = subprocess.run(full, capture_output=True, text=True, timeout=120)
        if res.returncode != 0:
            raise RuntimeError(f"{line} failed ({res.returncode}): {res.stdout}{res.stderr}")

    def start(self) -> None:
        self._run(str(PG_BIN / "pg_ctl"), "-D", str(self.data), "-l", str(self.log), "-w", "-t", "60",
                  "-o", f"-h 127.0.0.1 -p {self.port} -k {self.tmp} -c fsync=off -c max_connections=100",
                  "start")

    def stop(self) -> None:
        self._run(str(PG_BIN / "pg_ctl"), "-D", str(self.data), "-m", "fast", "-w", "stop")

    def restart(self) -> None:
        self._run(str(PG_BIN / "pg_ctl"), "-D", str(self.data), "-l", str(self.log), "-m", "fast",
                  "-w", "-t", "60", "restart")

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.stop()
        shutil.rmtree(self.tmp, ignore_errors=True)


@pytest.fixture(scope="session")
def postgres_url():
    """A :class:`PostgresServer` for the session: yields
    ``postgresql+psycopg://postgres@127.0.0.1:PORT/predef`` and stops it after the session."""
    server = PostgresServer()
    try:
        yield server.url()
    finally:
        server.close()


@pytest.fixture(scope="module")
def postgres_server():
    """A :class:`PostgresServer` of the test module's own, with password logins (its
    ``password``; ``url(password)`` for another one): the fault tests stop, start and restart it."""
    server = PostgresServer(password="predef-faults")
    try:
        yield server
    finally:
        server.close()
