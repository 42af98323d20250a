"""A log line reaches stderr in one write, so children sharing a log file cannot split each other's lines."""

from __future__ import annotations

import io
import subprocess
import sys

from coneqsa.logline import log_line


class _Writes(io.StringIO):
    def __init__(self) -> None:
        super().__init__()
        self.calls: list[str] = []

    def write(self, s: str) -> int:
        self.calls.append(s)
        return super().write(s)


def test_one_write_per_line(monkeypatch):
    sink = _Writes()
    monkeypatch.setattr(sys, "stderr", sink)
    log_line("body: serving on redis://x prefix 'coneqsa' as body-vm-1")
    log_line("pool: serving")
    assert sink.calls == ["body: serving on redis://x prefix 'coneqsa' as body-vm-1\n", "pool: serving\n"]


def test_many_processes_on_one_file_keep_whole_lines(tmp_path):
    """Eight processes writing 300 lines each to one inherited stderr: every line comes out whole."""
    code = ("import sys; from coneqsa.logline import log_line\n"
            "for i in range(300): log_line(f'{sys.argv[1]}: line {i} ' + 'x' * 40)")
    log = tmp_path / "shared.log"
    with log.open("w") as f:
        procs = [subprocess.Popen([sys.executable, "-c", code, f"p{k}"], stderr=f) for k in range(8)]
        assert all(p.wait(timeout=60) == 0 for p in procs)
    lines = log.read_text().splitlines()
    assert len(lines) == 8 * 300
    assert all(line.startswith("p") and line.endswith("x" * 40) and line.count(":") == 1 for line in lines)
