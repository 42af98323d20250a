"""What a faulty model server costs a bench: ``coneqsa bench`` against loopback servers of each kind.

Every reasoning role of a ``coneqsa.toml`` points at one loopback chat-completions server, and the
command a user runs (``coneqsa -q bench --scenes N --methods ... --config FILE``) runs against it, once
per server kind:

* ``valid``: answers as the symbolic reasoner would (``testing.symbolic_completion``): the baseline;
* ``not-json``: HTTP 200, ``application/json``, an HTML body (a proxy's error page);
* ``garbage``: well-formed completions whose content no role can use, in turn text that is not JSON,
  JSON off the schema, letters outside the options (``testing.garbage_completion``);
* ``429``: HTTP 429 to everything, ``Retry-After: 1`` (rate limited without end);
* ``429-absurd``: HTTP 429 to everything, ``Retry-After: 86400``;
* ``429-some``: answers as ``valid``, but every 5th request is a 429 with ``retry-after-ms: 200``.

Prints per kind: the exit code, the wall time, requests the server saw, model calls and fallbacks
(summary.json) and the bench's warning line; then each wall time over the median of the ``valid`` runs
(name ``valid`` more than once in ``--kinds`` to alternate it with the others). Asserts nothing.

    python benchmarks/model_faults.py [--scenes 2] [--methods coneqsa,explore-eqa] [--workers 1] [--src DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from coneqsa.reasoning.openai.backends import REASONING_ROLES
from coneqsa.reasoning.openai.testing import garbage_completion, symbolic_completion

#: (status, headers, body bytes) of one reply, from the request body and the request's number (from 0).
Reply = tuple[int, dict[str, str], bytes]
_JSON = {"content-type": "application/json"}


def _json(status: int, data: dict, **headers: str) -> Reply:
    return status, {**_JSON, **headers}, json.dumps(data).encode()


def _valid(body: dict, n: int) -> Reply:
    return _json(200, symbolic_completion(body))


def _not_json(body: dict, n: int) -> Reply:
    return 200, _JSON, b"<html><body><h1>502 Bad Gateway</h1><p>nginx</p></body></html>"


def _garbage(body: dict, n: int) -> Reply:
    return _json(200, garbage_completion(body, ("text", "schema", "letter")[n % 3]))


def _limited(retry_after: str) -> Callable[[dict, int], Reply]:
    return lambda body, n: _json(429, {"error": {"message": "rate limited"}}, **{"retry-after": retry_after})


def _some_limited(body: dict, n: int) -> Reply:
    if n % 5 == 4:
        return _json(429, {"error": {"message": "rate limited"}}, **{"retry-after-ms": "200", "retry-after": "1"})
    return _valid(body, n)


KINDS: dict[str, Callable[[dict, int], Reply]] = {
    "valid": _valid, "not-json": _not_json, "garbage": _garbage, "429": _limited("1"),
    "429-absurd": _limited("86400"), "429-some": _some_limited,
}


class FaultServer:
    """``with FaultServer(reply) as url:`` a threaded loopback server answering every POST with ``reply``."""

    def __init__(self, reply: Callable[[dict, int], Reply]) -> None:
        self.requests = 0
        lock = threading.Lock()
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: object) -> None:
                pass

            def do_POST(self) -> None:
                body = json.loads(self.rfile.read(int(self.headers.get("content-length", 0))))
                with lock:
                    n, outer.requests = outer.requests, outer.requests + 1
                status, headers, data = reply(body, n)
                self.send_response(status)
                for k, v in {**headers, "content-length": str(len(data))}.items():
                    self.send_header(k, v)
                self.end_headers()
                self.wfile.write(data)

        self._server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)

    def __enter__(self) -> str:
        self._thread.start()
        return f"http://127.0.0.1:{self._server.server_address[1]}/v1"

    def __exit__(self, *exc: object) -> None:
        self._server.shutdown()
        self._server.server_close()


def _toml(path: Path, url: str) -> Path:
    lines = []
    for role in REASONING_ROLES:  # the documented defaults: max_retries 3, max_retry_after_s 10, breaker 3 / 30 s
        lines += [f"[roles.{role}]", 'backend = "openai"', f'base_url = "{url}"', 'model = "fault-test"', ""]
    path.write_text("\n".join(lines))
    return path


def _bench(kind: str, args: argparse.Namespace, tmp: Path) -> dict:
    server = FaultServer(KINDS[kind])
    with server as url:
        cmd = [sys.executable, "-m", "coneqsa.cli", "-q", "bench", "--scenes", str(args.scenes), "--methods",
               args.methods, "--workers", str(args.workers), "--config", str(_toml(tmp / f"{kind}.toml", url)),
               "--out", str(tmp / kind), "--force"]
        env = {**os.environ, "PYTHONPATH": args.src} if args.src else None
        t0 = time.perf_counter()
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout, env=env)
            rc, stderr = r.returncode, r.stderr
        except subprocess.TimeoutExpired:
            rc, stderr = None, f"not finished after {args.timeout} s"
        wall = time.perf_counter() - t0
    summary_path = tmp / kind / "summary.json"
    costs = {}
    if rc == 0 and summary_path.is_file():
        costs = {m: row.get("model_calls", {}) for m, row in json.loads(summary_path.read_text()).items()}
    return {"rc": rc, "wall": wall, "stderr": stderr.strip(), "costs": costs, "seen": server.requests}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=2)
    ap.add_argument("--methods", default="coneqsa,explore-eqa")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--kinds", default=",".join(KINDS), help="comma-separated server kinds, valid first")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds one bench may take")
    ap.add_argument("--src", help="run the benches from this src/ folder (another checkout: before/after figures)")
    args = ap.parse_args()
    kinds = args.kinds.split(",")
    src = f" from {args.src}" if args.src else ""
    print(f"coneqsa bench --scenes {args.scenes} --methods {args.methods} --workers {args.workers}{src}; "
          f"load average {os.getloadavg()[0]:.2f} at start")
    walls: list[tuple[str, float, object]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in kinds:
            got = _bench(kind, args, Path(tmp))
            walls.append((kind, got["wall"], got["rc"]))
            calls = sum(c.get("model_calls", 0) for c in got["costs"].values())
            falls = sum(c.get("fallbacks", 0) for c in got["costs"].values())
            print(f"\n{kind:10s} rc {got['rc']}  {got['wall']:6.1f} s wall  requests seen {got['seen']}  "
                  f"model calls {calls}  fallbacks {falls}  (load average {os.getloadavg()[0]:.2f})")
            for line in got["stderr"].splitlines():
                print(f"  stderr: {line}")
    valid = sorted(w for k, w, _ in walls if k == "valid")
    if valid:
        base = valid[len(valid) // 2]
        print(f"\nwall time over the valid server's ({base:.1f} s, median of {len(valid)}):")
        for kind, wall, rc in walls:
            print(f"  {kind:10s} {wall / base:5.2f}x  (rc {rc})")

if __name__ == "__main__":
    main()
