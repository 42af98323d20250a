"""A throw-away ``redis-server`` on a free loopback port, for tests and benchmarks (no fake Redis), and
``coneqsa serve all`` run as a child process against it (``ServeAll``).

``LocalRedis.start()`` needs the ``redis-server`` binary (Debian: ``apt-get install redis-server``);
``find_redis_server()`` says whether it is there. The server keeps its files in ``workdir``, so a
restart with ``appendonly=True`` finds its AOF again; with ``unix`` its URL is the server's Unix socket.
With ``tls`` (a folder from ``make_tls_files``) it
listens on TLS only and its URL is ``rediss://`` with the test CA in the query.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["LocalRedis", "ServeAll", "find_redis_server", "free_port", "make_tls_files"]


def find_redis_server() -> str | None:
    return shutil.which("redis-server") or (
        "/usr/bin/redis-server" if Path("/usr/bin/redis-server").exists() else None)


def make_tls_files(folder: Path) -> Path | None:
    """A throw-away CA and a server certificate for 127.0.0.1 signed by it (``ca.crt``, ``server.crt``,
    ``server.key`` in ``folder``), made with the ``openssl`` command; None when it is not installed."""
    openssl = shutil.which("openssl")
    if openssl is None:
        return None
    folder.mkdir(parents=True, exist_ok=True)
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    (folder / "san.cnf").write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\n")
    for cmd in (
        ["req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.crt", "-days", "2", "-subj", "/CN=coneqsa test CA"],
        ["req", *ec, "-keyout", "server.key", "-out", "server.csr", "-subj", "/CN=localhost"],
        ["x509", "-req", "-in", "server.csr", "-CA", "ca.crt", "-CAkey", "ca.key", "-CAcreateserial",
         "-out", "server.crt", "-days", "2", "-extfile", "san.cnf"],
    ):
        subprocess.run([openssl, *cmd], cwd=folder, check=True, capture_output=True)
    return folder


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class LocalRedis:
    workdir: Path
    port: int = field(default_factory=free_port)
    appendonly: bool = False
    password: str | None = None
    tls: Path | None = None
    unix: bool = False  # also listen on ``workdir/redis.sock`` and give a ``unix://`` URL (no TCP stack)
    proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        auth = f"default:{self.password}@" if self.password else ""
        if self.unix:  # without the password: a unix:// URL carries none here
            return f"unix://{self.workdir.resolve() / 'redis.sock'}?db=0"
        if self.tls is not None:
            return f"rediss://{auth}127.0.0.1:{self.port}/0?ssl_ca_certs={self.tls / 'ca.crt'}"
        return f"redis://{auth}127.0.0.1:{self.port}/0"

    def start(self, timeout_s: float = 10.0) -> LocalRedis:
        binary = find_redis_server()
        if binary is None:
            raise FileNotFoundError("redis-server not found (Debian: apt-get install redis-server)")
        self.workdir.mkdir(parents=True, exist_ok=True)
        args = [binary, "--port", str(self.port), "--bind", "127.0.0.1", "--dir", str(self.workdir), "--save", "",
                "--appendonly", "yes" if self.appendonly else "no", "--appendfsync", "always"]
        if self.tls is not None:
            args[1:3] = ["--port", "0", "--tls-port", str(self.port), "--tls-cert-file", str(self.tls / "server.crt"),
                         "--tls-key-file", str(self.tls / "server.key"), "--tls-ca-cert-file",
                         str(self.tls / "ca.crt"), "--tls-auth-clients", "no"]
        if self.password:
            args += ["--requirepass", self.password]
        if self.unix:
            args += ["--unixsocket", str(self.workdir.resolve() / "redis.sock"), "--unixsocketperm", "700"]
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    return self
            except OSError:
                if self.proc.poll() is not None:
                    break
                time.sleep(0.05)
        self.stop()
        raise RuntimeError(f"redis-server did not start on port {self.port}")

    def restart(self) -> LocalRedis:
        """Stop (a clean shutdown writes the AOF) and start again on the same port and folder."""
        self.stop()
        return self.start()

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.proc = None


class ServeAll:
    """``coneqsa serve all ARGS`` as a child process on ``url``; knows the pid of each role from its log."""

    def __init__(self, url: str, log: Path, *args: str) -> None:
        self.log = log
        env = {**os.environ, "CONEQSA_REDIS": url}
        self.proc = subprocess.Popen([sys.executable, "-m", "coneqsa.cli", "serve", "all", *args,
                                      "--claim-idle-ms", "600", "--verbose"],
                                     env=env, stdout=subprocess.DEVNULL, stderr=log.open("w"))

    def pid(self, role: str) -> int:
        found = re.findall(rf"^{role}: serving on .* as {role}-.*-(\d+)$", self.log.read_text(), re.M)
        return int(found[-1]) if found else -1

    def wait_serving(self, role: str, not_pid: int = -1, timeout_s: float = 60.0) -> int:
        """The pid of ``role``'s child once it serves (another than ``not_pid``); AssertionError with the
        log when it does not within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            p = self.pid(role)
            if p not in (-1, not_pid):
                return p
            time.sleep(0.1)
        raise AssertionError(f"{role} did not start; log:\n{self.log.read_text()}")

    @classmethod
    @contextmanager
    def serving(cls, url: str, log: Path, roles: Iterable[str], *args: str) -> Iterator[ServeAll]:
        """Started and serving every one of ``roles``; stopped on leaving, also when a role never starts
        (an orphaned supervisor would restart its children forever)."""
        svc = cls(url, log, *args)
        try:
            for role in roles:
                svc.wait_serving(role)
            yield svc
        finally:
            svc.stop()

    def stop(self) -> None:
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
