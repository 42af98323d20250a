"""The web console under load: 20 browsers' worth of event streams and 5 askers for 60 s, bounded.

Starts `coneqsa console --house N` (the agent in its process; or, with ``--redis URL``, a console on the live
agent of that deployment, which you start yourself with `coneqsa live`) on a free loopback port, then, from this
process (asyncio, httpx): ``--streams`` clients read ``/api/events`` as a page does, and ``--askers`` people
each ask a question from a fixed list on ``/api/ask``, wait for its answer on their own stream (askers are
the first streams), pause a second and ask the next, until ``--seconds`` have passed. Then every stream must
hold every change: its ids follow on from the snapshot's without a gap, and it ends at the console's last
change (``/api/state``). Prints the ask-to-answer median and p99 for direct answers (memory answered, no
step of its own): those memory answered the moment the question was taken in (within the step it was heard
in), apart from those answered after waiting in the pool behind others; then answers after exploring; the
number of changes each stream received; and the CPU seconds of the console's process.
Usage: python benchmarks/console_load.py [--seconds 60] [--streams 20] [--askers 5] [--house 0] [--speed 10]
       [--redis URL] [--prefix P]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx

TOKEN = "load-benchmark-token-0123456789"
QUESTIONS = (  # about things most built-in houses hold; asked again and again, memory comes to answer them
    ("Is there a sofa in the living room?", ["Yes", "No"]),
    ("Is there a refrigerator in the kitchen?", ["Yes", "No"]),
    ("Is there a bed in the bedroom?", ["Yes", "No"]),
    ("Is there a toilet in the bathroom?", ["Yes", "No"]),
    ("Is there a dining table in the dining room?", ["Yes", "No"]),
    ("What colour is the sofa?", ["red", "blue", "gray", "brown"]),
    ("Is the stove on?", ["Yes", "No"]),
    ("Is there a chair in the kitchen?", ["Yes", "No"]),
)


@dataclass
class Stream:
    """What one page's stream received: every change's number, and when each question's answer came."""

    seqs: list[int] = field(default_factory=list)
    gaps: int = 0
    epoch: str = ""
    answered: dict[str, tuple[float, str, float]] = field(default_factory=dict)  # qid -> (monotonic, how, waited)
    waiters: dict[str, asyncio.Event] = field(default_factory=dict)


def _cpu_s(pid: int) -> float:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def _read(client: httpx.AsyncClient, s: Stream, stop: asyncio.Event) -> None:
    kind, eid = "", ""
    async with client.stream("GET", "/api/events", timeout=httpx.Timeout(60, read=60)) as r:
        r.raise_for_status()
        async for line in r.aiter_lines():
            if line.startswith("event: "):
                kind = line[7:]
            elif line.startswith("id: "):
                eid = line[4:]
            elif line.startswith("data: "):
                epoch, seq = eid.rsplit("-", 1)
                n = int(seq)
                if kind == "update" and s.seqs and n != s.seqs[-1] + 1:
                    s.gaps += 1
                s.seqs.append(n)
                s.epoch = epoch
                data = json.loads(line[6:])
                now = time.monotonic()
                for q in data.get("questions", ()):
                    if q.get("answer") and q["qid"] not in s.answered:
                        waited = q["answered_t"] - (q["asked_t"] if q["asked_t"] is not None else q["answered_t"])
                        s.answered[q["qid"]] = (now, q["status"], waited)
                        if q["qid"] in s.waiters:
                            s.waiters[q["qid"]].set()
            if stop.is_set():
                return


async def _asker(client: httpx.AsyncClient, i: int, s: Stream, end: float, out: list[tuple[float, str]],
                 step_s: float = 10.0) -> None:
    k = i
    while time.monotonic() < end:
        text, choices = QUESTIONS[k % len(QUESTIONS)]
        k += 1
        t0 = time.monotonic()
        r = await client.post("/api/ask", json={"text": text, "choices": choices, "user": f"asker{i}"},
                              headers={"x-coneqsa-token": TOKEN})
        if r.status_code != 202:
            raise SystemExit(f"asker {i}: {r.status_code} {r.text}")
        qid = r.json()["qid"]
        done = s.waiters.setdefault(qid, asyncio.Event())
        if qid in s.answered:
            done.set()
        try:
            await asyncio.wait_for(done.wait(), timeout=max(1.0, end - time.monotonic() + 30))
        except TimeoutError:
            continue
        when, status, waited = s.answered[qid]
        if status == "answered directly":  # at intake (within the step it was heard in), or after waiting
            status = "direct at intake" if waited <= step_s + 1e-6 else "direct after waiting"
        out.append((when - t0, status))
        await asyncio.sleep(1.0)


async def _load(url: str, streams: int, askers: int, seconds: float) -> tuple[list[Stream], list, int]:
    limits = httpx.Limits(max_connections=streams + askers + 4)
    async with httpx.AsyncClient(base_url=url, limits=limits) as client:
        stop = asyncio.Event()
        pages = [Stream() for _ in range(streams)]
        readers = [asyncio.create_task(_read(client, s, stop)) for s in pages]
        while not all(s.seqs for s in pages):
            await asyncio.sleep(0.05)
        end = time.monotonic() + seconds
        results: list[tuple[float, str]] = []
        await asyncio.gather(*(_asker(client, i, pages[i], end, results) for i in range(askers)))
        last = int((await client.get("/api/state")).json()["id"].rsplit("-", 1)[1])
        deadline = time.monotonic() + 30
        while any(s.seqs[-1] < last for s in pages) and time.monotonic() < deadline:
            await asyncio.sleep(0.1)
        stop.set()
        for t in readers:
            t.cancel()
        await asyncio.gather(*readers, return_exceptions=True)
        return pages, results, last


def _quantiles(xs: list[float]) -> str:
    if not xs:
        return "none"
    xs = sorted(xs)
    p99 = xs[min(len(xs) - 1, int(0.99 * len(xs)))]
    return (f"n={len(xs)}, median {statistics.median(xs) * 1000:.0f} ms, p99 {p99 * 1000:.0f} ms, "
            f"max {xs[-1] * 1000:.0f} ms")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--streams", type=int, default=20)
    ap.add_argument("--askers", type=int, default=5)
    ap.add_argument("--house", type=int, default=0)
    ap.add_argument("--speed", type=float, default=10.0)
    ap.add_argument("--redis", default=None, help="a deployment whose live agent you started (`coneqsa live`)")
    ap.add_argument("--prefix", default="coneqsa")
    a = ap.parse_args()
    if a.askers > a.streams:
        raise SystemExit("--askers must not exceed --streams (each asker reads its own stream)")
    cmd = [sys.executable, "-m", "coneqsa.cli", "console", "--port", "0"]
    cmd += ["--redis", a.redis, "--prefix", a.prefix] if a.redis else ["--house", str(a.house), "--speed", str(a.speed)]
    env = {k: v for k, v in os.environ.items() if k != "CONEQSA_REDIS"}
    console = subprocess.Popen(cmd, env={**env, "CONEQSA_CONSOLE_TOKEN": TOKEN}, text=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        head = console.stderr.readline() + console.stderr.readline()
        m = re.search(r"open (http://127\.0\.0\.1:\d+)/", head)
        if m is None:
            raise SystemExit(f"the console did not start:\n{head}{console.stderr.read()}")
        cpu0, t0 = _cpu_s(console.pid), time.monotonic()
        pages, results, last = asyncio.run(_load(m.group(1), a.streams, a.askers, a.seconds))
        wall, cpu = time.monotonic() - t0, _cpu_s(console.pid) - cpu0
    finally:
        console.send_signal(2)
        try:
            console.wait(timeout=30)
        except subprocess.TimeoutExpired:
            console.kill()
    where = f"the live agent on {a.prefix!r}" if a.redis else f"house {a.house} in the console's process, x{a.speed:g}"
    print(f"console load: {a.streams} event streams, {a.askers} askers, {a.seconds:g} s of asking, {where}")
    print(f"  questions answered: {len(results)}")
    for how, label in (("direct at intake", "direct, at intake (memory answered it when it came)"),
                       ("direct after waiting", "direct, after waiting in the pool (no step of its own)"),
                       ("answered after exploring", "after exploring for it")):
        print(f"  ask to answer, {label}: {_quantiles([d for d, s in results if s == how])}")
    got = [len(s.seqs) for s in pages]
    lost = [i for i, s in enumerate(pages) if s.gaps or s.seqs[-1] != last or len(set(s.seqs)) != len(s.seqs)
            or s.seqs != list(range(s.seqs[0], s.seqs[-1] + 1))]
    print(f"  changes: the console's last is {last}; each stream received {min(got)} to {max(got)} (from its "
          f"snapshot on); streams with a gap, a repeat or short of the last: {len(lost)} of {len(pages)}")
    print(f"  console process: {cpu:.1f} s CPU over {wall:.1f} s wall")
    if lost:
        raise SystemExit(f"streams {lost} lost updates")


if __name__ == "__main__":
    main()
