"""The README's picture of the web console: `coneqsa console` on a built-in house with three questions asked from
the page, photographed by Debian's Chromium (Playwright) once they are answered.

Usage: python scripts/console_screenshot.py [--out docs/console.png] [--house 3] [--speed 50]
(needs the console and test extras, and /usr/bin/chromium or CONEQSA_CHROMIUM)
"""

from __future__ import annotations

import argparse
import os
import shutil
from pathlib import Path

from playwright.sync_api import expect, sync_playwright

from coneqsa.console.access import Access
from coneqsa.console.embedded import EmbeddedAgent
from coneqsa.console.serve import ConsoleServer

QUESTIONS = (("alice", "Is there a sofa in the living room?", "Yes,No"), ("bob", "Is the stove on?", "Yes,No"),
             ("carol", "What colour is the bed?", "red,blue,white,black"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/console.png"))
    ap.add_argument("--house", type=int, default=3)
    ap.add_argument("--speed", type=float, default=50.0)
    a = ap.parse_args()
    chromium = os.environ.get("CONEQSA_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    token = "screenshot-token-0123456789"
    agent = EmbeddedAgent(a.house, speed=a.speed)
    server = ConsoleServer(agent, Access(token), port=0).start()
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, headless=True, args=["--no-sandbox"])
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(f"{server.url}/#token={token}")
            expect(page.locator("#link")).to_have_text("live", timeout=30_000)
            for user, text, choices in QUESTIONS:
                page.fill("#user", user)
                page.fill("#text", text)
                page.fill("#choices", choices)
                page.click("#send")
                expect(page.locator("#form-message")).to_contain_text("Asked as")
            for i, _ in enumerate(QUESTIONS, start=1):
                expect(page.locator(f'.card[data-qid$="-{i}"] .answer')).to_be_visible(timeout=120_000)
            a.out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(a.out), full_page=True)
            browser.close()
    finally:
        server.stop()
        agent.stop()
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
