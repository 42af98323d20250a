"""What running the modules as services on Redis costs: lockstep wall time over embedded, parser throughput.

Starts its own redis-server (loopback, free port) and `coneqsa serve all`, warms every service with
one episode, then times the same scenarios embedded and in lockstep, one episode at a time; then
pushes a burst of questions through one and two `coneqsa serve parser` consumers and prints
messages per second; then times `ask` to answer in live mode for a question memory answers.
Also prints the CPU seconds of every process involved (coordinator, services, redis-server; Linux
/proc), since on a loaded machine the wall time mostly measures how long woken processes wait for a core.
The ``floor`` part times the bare round trip lockstep needs per message (XADD + blocking XREAD against
one echoing process that reads with XREADGROUP and answers XADD + XACK in one write, on the same
``Lane`` as the services, no handler, no codec): what a message costs over Redis at the least.
Usage: python benchmarks/redis_overhead.py [--scenes 3] [--methods coneqsa,...] [--parts lockstep,parser,ask,floor]
       [--unix] (Redis over a Unix socket instead of loopback TCP)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import method
from coneqsa.protocol.codec import encode, to_line
from coneqsa.protocol.messages import QuestionAsked
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.runtime.redis import Keys, connect
from coneqsa.runtime.redis._episodes import EpisodeConfig
from coneqsa.runtime.redis._wire import Lane, entries
from coneqsa.runtime.redis.live_clients import ask
from coneqsa.runtime.redis.lockstep import new_run, run_episode
from coneqsa.runtime.redis.testing import LocalRedis


def _spawn(url: str, role: str, prefix: str, log: Path, *extra: str) -> subprocess.Popen:
    """``coneqsa serve ROLE`` (or ``coneqsa live`` when ``role`` is "live") as a child process."""
    env = {**os.environ, "CONEQSA_REDIS": url}
    cmd = ["live", *extra] if role == "live" else ["serve", role, *extra]
    return subprocess.Popen([sys.executable, "-m", "coneqsa.cli", *cmd, "--prefix", prefix],
                            env=env, stdout=subprocess.DEVNULL, stderr=log.open("w"))


def _wait_lines(log: Path, needle: str, n: int, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while log.read_text().count(needle) < n:
        if time.monotonic() > deadline:
            raise SystemExit(f"services did not start:\n{log.read_text()}")
        time.sleep(0.1)


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process so far (0 where /proc is not there)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _children(pid: int) -> list[int]:
    """``pid`` and its descendants (the `serve all` supervisor and its services)."""
    out = [pid]
    for d in Path("/proc").glob("[0-9]*"):
        try:
            if int(d.joinpath("stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                out += _children(int(d.name))
        except (OSError, ValueError):
            continue
    return out


def _label(pid: int, redis_pid: int) -> str:
    """``redis-server``, ``serve all`` or the role a ``coneqsa serve ROLE`` process runs."""
    if pid == redis_pid:
        return "redis-server"
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return str(pid)
    i = argv.index(b"serve") if b"serve" in argv else -1
    return argv[i + 1].decode() if 0 <= i < len(argv) - 1 else str(pid)


def lockstep_vs_embedded(url: str, tmp: Path, n_scenes: int, names: list[str], redis_pid: int) -> None:
    ds = generate_dataset("test", n_scenes + 1, 0)
    warm, scenarios = ds.scenarios[0], ds.scenarios[1:]
    log = tmp / "serve-all.log"
    proc = _spawn(url, "all", "bench", log)
    try:
        _wait_lines(log, "serving on", 9)
        client, keys, kit = connect(url), Keys("bench"), Toolkit()
        run = new_run(client, keys)
        for name in names:  # warm every service (imports, numba caches, classifier) and the embedded side
            run_episode(client, keys, run, warm, name)
            run_scenario(warm, method(name), toolkit=kit)
        emb = red = emb_cpu = red_cpu = coord_cpu = 0.0
        msgs = 0
        _sent(client, keys)  # count from here on
        pids = [*_children(proc.pid), redis_pid]
        start_cpu = {p: _cpu_s(p) for p in pids}
        print(f"{'episode':32s} {'steps':>5s} {'msgs':>5s} {'embedded s':>10s} {'lockstep s':>10s} {'ratio':>6s}")
        for name in names:
            for sc in scenarios:
                t, c = time.perf_counter(), time.process_time()
                e = run_scenario(sc, method(name), toolkit=kit)
                te, emb_cpu = time.perf_counter() - t, emb_cpu + time.process_time() - c
                others = sum(map(_cpu_s, pids))
                t, c = time.perf_counter(), time.process_time()
                r = run_episode(client, keys, run, sc, name)
                tr = time.perf_counter() - t
                coord_cpu += time.process_time() - c
                red_cpu += time.process_time() - c + sum(map(_cpu_s, pids)) - others
                assert list(map(to_line, r.events)) == list(map(to_line, e.events)), "logs differ"
                n = _sent(client, keys)
                msgs += n
                emb, red = emb + te, red + tr
                print(f"{sc.id + '/' + name:32s} {e.steps:5d} {n:5d} {te:10.3f} {tr:10.3f} {tr / te:6.2f}")
        print(f"total: embedded {emb:.2f} s, lockstep {red:.2f} s, lockstep/embedded = {red / emb:.2f}x; "
              f"{1000 * (red - emb) / max(msgs, 1):.2f} ms of overhead per message ({msgs} messages)")
        print(f"cpu: embedded {emb_cpu:.2f} s, lockstep {red_cpu:.2f} s (coordinator + services + redis-server), "
              f"ratio {red_cpu / max(emb_cpu, 1e-9):.2f}x; load average now {os.getloadavg()[0]:.1f}")
        per = {_label(p, redis_pid): 1000 * (_cpu_s(p) - start_cpu[p]) / max(msgs, 1) for p in pids}
        print("cpu ms per message: coordinator " + f"{1000 * coord_cpu / max(msgs, 1):.3f}, " + ", ".join(
            f"{k} {v:.3f}" for k, v in sorted(per.items(), key=lambda kv: -kv[1]) if v > 0.0005))
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def _sent(client, keys: Keys) -> int:
    """Messages the last episode sent: entries added to the type streams since the previous call."""
    total = sum(int(client.xinfo_stream(k)["entries-added"]) for k in client.scan_iter(f"{keys.prefix}:stream:*"))
    prev = getattr(_sent, "prev", 0)
    _sent.prev = total  # type: ignore[attr-defined]
    return total - prev


def parser_throughput(url: str, tmp: Path, consumers: int, n_episodes: int = 40, per_episode: int = 5) -> float:
    """Questions per second through ``consumers`` parser processes (each episode gets ``per_episode``)."""
    prefix = f"parser{consumers}-{per_episode}"
    client, keys = connect(url), Keys(prefix)
    ds = generate_dataset("test", 1, 0)
    sc = ds.scenarios[0]
    logs = [tmp / f"{prefix}-{i}.log" for i in range(consumers)]
    procs = [_spawn(url, "parser", prefix, lg) for lg in logs]
    try:
        for lg in logs:
            _wait_lines(lg, "serving on", 1)
        texts = [(q.text, q.choices) for q in sc.questions]

        def burst(run: str) -> float:
            eps = []
            for e in range(n_episodes):
                cfg = EpisodeConfig(method="coneqsa", seed=e,
                                    scenario=sc.model_copy(update={"id": f"s{e}"}))
                client.set(keys.episode(run, cfg.episode), cfg.model_dump_json(), ex=600)
                eps.append(cfg.episode)
            t0 = time.perf_counter()
            pipe = client.pipeline(transaction=False)
            for k in range(per_episode):
                for ep in eps:
                    text, choices = texts[k % len(texts)]
                    m = QuestionAsked(t=float(k), qid=f"q{k}", text=text, choices=choices, id=f"{ep}#{k}", episode=ep)
                    pipe.xadd(keys.stream("question_asked"), {"m": encode(m), "run": run})
            pipe.execute()
            want = n_episodes * per_episode
            while sum(client.xlen(keys.reply(run, ep)) for ep in eps) < want:
                time.sleep(0.002)
            return want / (time.perf_counter() - t0)

        burst(new_run(client, keys))  # warm-up: builds, imports, caches
        return burst(new_run(client, keys))
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)


def ask_latency(url: str, tmp: Path, n: int = 5, services: bool = False) -> list[float]:
    """Wall seconds from ``ask`` to its answer for a question memory answers directly (agent standing);
    with ``services``, `coneqsa live --services` on a `coneqsa serve all` of its own."""
    log = tmp / f"live-{services}.log"
    serve = _spawn(url, "all", "live", tmp / "live-serve.log") if services else None
    if serve is not None:
        _wait_lines(tmp / "live-serve.log", "serving on", 9)
    proc = _spawn(url, "live", "live", log, "--scene", "3", "--speed", "50", *(["--services"] if services else []))
    try:
        _wait_lines(log, "waiting for questions", 1)
        client, keys = connect(url), Keys("live")
        ask(client, keys, "Is the stove on?", ["Yes", "No"], user="warm")  # explores; memory then holds the stove
        out = []
        for _ in range(n):
            t = time.perf_counter()
            ask(client, keys, "Is there a stove in the kitchen?", ["Yes", "No"], user="bench")
            out.append(time.perf_counter() - t)
        return out
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        if serve is not None:
            serve.terminate()
            serve.wait(timeout=30)


def _echo(url: str, n: int) -> None:
    """The far end of ``round_trip``: answer ``n`` entries of ``floor:in``, each with XADD + XACK and the
    next blocking XREADGROUP in the same write (as a service commits)."""
    lane = Lane(connect(url))
    read = ("XREADGROUP", "GROUP", "g", "c", "COUNT", 16, "BLOCK", 5000, "STREAMS", "floor:in", ">")
    got = lane.call(read)[0]
    for i in range(n):
        _s, eid, f = entries(got)[0]
        more = (read,) if i < n - 1 else ()
        got = lane.call(("XADD", "floor:out", "*", "id", f[b"id"], "m", f[b"m"]), ("XACK", "floor:in", "g", eid),
                        *more)[-1]


def round_trip(url: str, n: int = 2000, size: int = 300) -> float:
    """Seconds per bare lockstep round trip (see the module docstring), over ``n`` messages of ``size`` bytes."""
    client = connect(url)
    client.delete("floor:in", "floor:out")
    client.xgroup_create("floor:in", "g", id="$", mkstream=True)
    echo = subprocess.Popen([sys.executable, __file__, "--echo", url, str(n + 200)])
    lane, cursor, body = Lane(client), b"0-0", b"x" * size
    try:
        for i in range(n + 200):  # the first 200 warm up
            if i == 200:
                t = time.perf_counter()
            got = lane.call(("XADD", "floor:in", "*", "id", i, "m", body),
                            ("XREAD", "COUNT", 16, "BLOCK", 5000, "STREAMS", "floor:out", cursor))[-1]
            cursor = entries(got)[-1][1]
        return (time.perf_counter() - t) / n
    finally:
        echo.wait(timeout=30)


def main() -> None:
    if sys.argv[1:2] == ["--echo"]:
        _echo(sys.argv[2], int(sys.argv[3]))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=3)
    ap.add_argument("--methods", default="coneqsa,explore-eqa")
    ap.add_argument("--parts", default="lockstep,parser,ask,floor", help="which measures to run (comma-separated)")
    ap.add_argument("--unix", action="store_true", help="talk to Redis over a Unix socket, not loopback TCP")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        srv = LocalRedis(tmp / "redis", unix=args.unix).start()
        try:
            print(f"cpus: {os.cpu_count()}, load average: {os.getloadavg()[0]:.1f}")
            try:
                import hiredis  # noqa: F401

                print("redis-py parser: hiredis")
            except ImportError:
                print("redis-py parser: pure Python (pip install hiredis for a faster one)")
            if "lockstep" in parts:
                lockstep_vs_embedded(srv.url, tmp, args.scenes, args.methods.split(","), srv.proc.pid)
            if "floor" in parts:
                rt = round_trip(srv.url)
                print(f"floor: {1e3 * rt:.3f} ms per bare round trip (XADD + XREAD <-> XREADGROUP, XADD + XACK), "
                      f"the least a lockstep message costs over {'a Unix socket' if args.unix else 'loopback TCP'}")
            for per in (5, 1) if "parser" in parts else ():
                for n in (1, 2):
                    q = parser_throughput(srv.url, tmp, n, n_episodes=200 // per, per_episode=per)
                    print(f"parser: {q:.0f} questions/s with {n} consumer(s), {per} question(s) per episode")
            for services in (False, True) if "ask" in parts else ():
                lat = sorted(ask_latency(srv.url, tmp, services=services))
                where = "on the services" if services else "in process"
                print(f"ask -> answer from memory (live {where}, agent standing): median "
                      f"{1000 * lat[len(lat) // 2]:.1f} ms, max {1000 * lat[-1]:.1f} ms over {len(lat)} questions")
        finally:
            srv.stop()


if __name__ == "__main__":
    main()
