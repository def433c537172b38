"""A real PostgreSQL server for the store's tests: the one ``KINVERIFY_TEST_POSTGRES`` names
(``.ci/run`` starts one), or one started here from the machine's PostgreSQL binaries on the
loopback interface, in a temporary folder, for the test session. None (with the reason) when
neither can be had: the PostgreSQL tests are then skipped, saying why. Never a mock."""

from __future__ import annotations

import glob
import os
import shutil
import socket
import subprocess
import tempfile
import time
import uuid
from pathlib import Path


def _binaries() -> Path | None:
    for name in ("initdb", "pg_ctl"):
        found = shutil.which(name)
        if found:
            return Path(found).resolve().parent
    versions = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    return Path(versions[-1]).parent if versions else None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """A started server (stopped by :meth:`stop`), or the reason there is none."""

    def __init__(self) -> None:
        self.url: str | None = None
        self.reason = ""
        self._folder: str | None = None
        self._pg_ctl: list[str] = []
        env = os.environ.get("KINVERIFY_TEST_POSTGRES")
        if env:
            self.url = env
            return
        try:
            self._start()
        except Exception as e:  # any failure to start one is a reason to skip, said
            self.reason = f"no PostgreSQL server could be started locally: {e}"
            self.stop()

    def _start(self) -> None:
        bin_dir = _binaries()
        if bin_dir is None:
            raise RuntimeError("no initdb/pg_ctl found (install Debian's postgresql)")
        as_user: list[str] = []
        if os.geteuid() == 0:   # the server refuses root: run it as the postgres user
            if shutil.which("runuser") is None:
                raise RuntimeError("running as root without runuser")
            as_user = ["runuser", "-u", "postgres", "--"]
        self._folder = tempfile.mkdtemp(prefix="kinverify-pg-")
        data = Path(self._folder) / "data"
        if as_user:
            shutil.chown(self._folder, "postgres")
        os.chmod(self._folder, 0o755)
        port = _free_port()
        subprocess.run([*as_user, str(bin_dir / "initdb"), "-D", str(data), "-A", "trust",
                        "-U", "postgres", "--no-sync"], check=True, capture_output=True)
        self._pg_ctl = [*as_user, str(bin_dir / "pg_ctl"), "-D", str(data)]
        subprocess.run([*self._pg_ctl, "-w", "-l", str(Path(self._folder) / "log"), "-o",
                        f"-c listen_addresses=127.0.0.1 -c port={port} "
                        f"-c unix_socket_directories={self._folder} -c fsync=off",
                        "start"], check=True, capture_output=True, timeout=60)
        self.url = f"postgresql://postgres@127.0.0.1:{port}/postgres"
        for _ in range(50):
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=1):
                    return
            except OSError:
                time.sleep(0.1)
        raise RuntimeError("the server did not listen")

    def new_database(self) -> str:
        """A fresh, empty database on the server; its URL."""
        import psycopg

        assert self.url is not None
        name = f"kv_{uuid.uuid4().hex[:12]}"
        with psycopg.connect(self.url, autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        return self.url.rsplit("/", 1)[0] + f"/{name}"

    def stop(self) -> None:
        if self._pg_ctl:
            subprocess.run([*self._pg_ctl, "-m", "immediate", "stop"], capture_output=True,
                           check=False)
            self._pg_ctl = []
        if self._folder:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None
