"""Lockstep equality at full size: every method on 5 scenarios, `bench --runtime redis` against embedded.

Starts its own redis-server (loopback, free port) and `coneqsa serve all`, runs `coneqsa bench` twice
into two folders (embedded, then lockstep over the services) and compares every file byte for byte:
summary.json, questions.csv and each episode record (its measured wall time aside). Prints the files
that differ (none, if the runtimes agree) and both wall times; exits 1 on any difference.
Usage: python benchmarks/redis_equality.py [--scenes 5] [--methods all] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from coneqsa.runtime.redis.testing import LocalRedis


def _files(folder: Path) -> dict[Path, bytes | dict]:
    """Each output file's bytes; an episode record (``episodes/``) as JSON without its wall time."""
    out: dict[Path, bytes | dict] = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.parent.parent.name == "episodes":
            rec = json.loads(p.read_text())
            rec.pop("wall_s", None)
            out[p.relative_to(folder)] = rec
        elif p.is_file():
            out[p.relative_to(folder)] = p.read_bytes()
    return out


def _bench(args: list[str], out: Path, env: dict[str, str]) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", "bench", *args, "--out", str(out)], check=True,
                   env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def _how(a: bytes | dict | None, b: bytes | dict | None) -> str:
    """Which fields of two episode records differ (nothing for other files)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return ": " + ", ".join(sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k)))
    return ""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=5)
    ap.add_argument("--methods", default="all")
    ap.add_argument("--workers", type=int, default=2, help="episodes at once (the bench's --workers)")
    args = ap.parse_args()
    common = ["--scenes", str(args.scenes), "--methods", args.methods, "--workers", str(args.workers)]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        srv = LocalRedis(tmp / "redis").start()
        env = {k: v for k, v in os.environ.items() if k != "CONEQSA_REDIS"}
        log = tmp / "serve.log"
        serve = subprocess.Popen([sys.executable, "-m", "coneqsa.cli", "serve", "all"],
                                 env={**env, "CONEQSA_REDIS": srv.url}, stdout=subprocess.DEVNULL,
                                 stderr=log.open("w"))
        try:
            deadline = time.monotonic() + 120
            while log.read_text().count("serving on") < 9:
                if time.monotonic() > deadline or serve.poll() is not None:
                    print(f"services did not start:\n{log.read_text()}")
                    return 1
                time.sleep(0.1)
            t_emb = _bench(common, tmp / "embedded", env)
            t_red = _bench([*common, "--runtime", "redis", "--redis", srv.url], tmp / "redis-run", env)
        finally:
            serve.terminate()
            serve.wait(timeout=30)
            srv.stop()
        emb, red = _files(tmp / "embedded"), _files(tmp / "redis-run")
    episodes = sum(1 for f in emb if f.parts[0] == "episodes")
    differ = sorted(str(f) for f in emb.keys() | red.keys() if emb.get(f) != red.get(f))
    print(f"{episodes} episodes ({args.methods} methods x {args.scenes} scenarios), {len(emb)} files; "
          f"embedded {t_emb:.1f} s, lockstep {t_red:.1f} s (--workers {args.workers})")
    print(f"files that differ: {len(differ)}" + "".join(f"\n  {f}{_how(emb.get(Path(f)), red.get(Path(f)))}"
                                                     for f in differ))
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
