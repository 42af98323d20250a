"""The console in a real browser: Debian's Chromium driven by Playwright, two pages on one console with the
agent in this process. A question asked in one page is listed in both, its answer arrives in both and is
highlighted for the one who asked, refused questions say why on the page, and neither page misses an update
(every event's sequence number follows the last). A screenshot is kept in the test's folder."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pytest

pytest.importorskip("starlette", reason="the console extra is not installed")
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright (the test extra) is not installed")

from coneqsa.console.access import Access  # noqa: E402
from coneqsa.console.embedded import EmbeddedAgent  # noqa: E402
from coneqsa.console.serve import ConsoleServer  # noqa: E402

pytestmark = pytest.mark.slow  # a browser and an agent exploring a house: a few seconds

TOKEN = "b" * 24
CHROMIUM = os.environ.get("CONEQSA_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"


@pytest.fixture
def browser():
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (Debian: apt-get install chromium; .ci/run installs it)")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        try:
            yield b
        finally:
            b.close()


def _ask(page, text: str, choices: str = "Yes,No", user: str = "alice") -> None:
    page.fill("#user", user)
    page.fill("#text", text)
    page.fill("#choices", choices)
    page.click("#send")


def test_two_pages_see_a_question_and_its_answer_and_a_refused_one_says_why(browser, tmp_path):
    expect = sync_api.expect
    agent = EmbeddedAgent(0, speed=200)
    server = ConsoleServer(agent, Access(TOKEN), port=0).start()
    try:
        context = browser.new_context(viewport={"width": 1400, "height": 950})
        asker, watcher = context.new_page(), context.new_page()  # a tab each: its own token and questions
        asker.goto(f"{server.url}/#token={TOKEN}")
        watcher.goto(server.url)
        for page in (asker, watcher):
            expect(page.locator("#link")).to_have_text("live", timeout=15_000)
            expect(page.locator("#house")).to_contain_text("house 0")
        assert "token" not in asker.url  # the token left the address bar

        _ask(asker, "Is there a sofa in the living room?")
        expect(asker.locator("#form-message")).to_contain_text("Asked as alice-1")
        for page in (asker, watcher):
            card = page.locator('.card[data-qid="alice-1"]')
            expect(card).to_contain_text("Is there a sofa in the living room?", timeout=10_000)
            expect(card).to_contain_text("asked by alice")
            expect(card).to_have_attribute("data-status", "answered after exploring", timeout=30_000)
            expect(card.locator(".answer")).to_contain_text("confidence")
            expect(card.locator(".evidence li").first).to_be_visible()
        expect(asker.locator('.card[data-qid="alice-1"]')).to_have_class("card mine answered")
        expect(watcher.locator('.card[data-qid="alice-1"]')).to_have_class("card")
        expect(asker.locator("#form-message")).to_contain_text("Your question alice-1 was answered")
        assert int(asker.locator("#step").inner_text()) >= 1

        refusals = [("", "Yes,No", "text: is empty"), ("Is the stove on?", "a,b,c,d,e", "choices: 5 given"),
                    ("Is the oven\x07 on?", "Yes,No", "text: contains control or invisible characters"),
                    ("x" * 100_000, "Yes,No", "(body): "), ("x" * 400, "Yes,No", "text: 400 characters")]
        for text, choices, says in refusals:
            _ask(asker, text, choices)
            expect(asker.locator("#form-message")).to_contain_text(says)
            expect(asker.locator("#form-message")).to_have_class("error")
        # What a browser sends for text that is not UTF-8: an unpaired surrogate, JSON-escaped.
        asker.evaluate("document.getElementById('text').value = 'Is it on?\\ud800'")
        asker.click("#send")
        expect(asker.locator("#form-message")).to_contain_text("text: contains control or invisible characters")
        watcher.fill("#token", "not-the-token-at-all")
        _ask(watcher, "Is the stove on?", user="mallory")
        expect(watcher.locator("#form-message")).to_contain_text("token refused")

        _ask(asker, "Is the stove on?", user="alice")  # the agent is still there after all of it
        expect(asker.locator('.card[data-qid="alice-2"]')).to_have_attribute(
            "data-status", "answered after exploring", timeout=30_000)
        expect(watcher.locator('.card[data-qid="alice-2"] .answer')).to_be_visible()
        assert watcher.locator('.card[data-qid^="mallory"]').count() == 0
        for page in (asker, watcher):  # every update reached both pages, in order
            deadline = time.monotonic() + 10
            while (seen := page.evaluate("window.coneqsaConsole"))["lastSeq"] < agent.feed.seq < 10**9:
                assert time.monotonic() < deadline, (seen, agent.feed.seq)
                time.sleep(0.1)
            assert seen["gaps"] == 0 and seen["lastSeq"] == agent.feed.seq, seen
        shot = tmp_path / "console.png"
        asker.screenshot(path=str(shot), full_page=True)
        assert shot.stat().st_size > 10_000
        print(f"screenshot: {shot}")
    finally:
        server.stop()
        agent.stop()
