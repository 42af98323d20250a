"""One line of log to stderr in a single write.

``print(text, file=sys.stderr)`` writes the text and the newline in two calls. The children of
``coneqsa serve all`` share their supervisor's stderr, so a line could come out split around another child's
line (seen in CI: ``...as generator-vm-6916body: serving on ...``). One ``write`` of the whole line to a
shared regular file or pipe is not torn that way.
"""

from __future__ import annotations

import sys

__all__ = ["log_line"]


def log_line(text: str) -> None:
    """Write ``text`` and its newline to stderr as one write, then flush."""
    sys.stderr.write(text + "\n")
    sys.stderr.flush()
