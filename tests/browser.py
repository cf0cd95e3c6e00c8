"""A page opened in headless Chromium (Debian's ``chromium``, driven by Playwright): its console errors,
the size each image and SVG rendered at, and a full-page screenshot.

Run as a script, it remakes ``docs/report.png``, the screenshot of the disaster_rescue report in
docs/report.md: ``python tests/browser.py`` from the project root (needs graphviz and chromium).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SIZES = "els => els.map(e => { const r = e.getBoundingClientRect(); return [e.tagName, r.width, r.height]; })"


def open_page(page: Path, screenshot: Path, width: int = 1280) -> tuple[list[str], list[tuple[str, float, float]]]:
    """Load ``page``; return its console errors and each top-level ``img``/``svg`` with its rendered size."""
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=shutil.which("chromium"), args=["--no-sandbox"])
        try:
            tab = browser.new_page(viewport={"width": width, "height": 900})
            tab.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            tab.on("pageerror", lambda e: errors.append(str(e)))
            tab.goto(page.resolve().as_uri(), wait_until="load")
            sizes = tab.eval_on_selector_all("img, svg:not(svg svg)", SIZES)
            tab.screenshot(path=str(screenshot), full_page=True)
        finally:
            browser.close()
    return errors, [tuple(s) for s in sizes]


# For each selector, the element under the mouse when it hovers over the first element matching it: the
# text of the <title> a browser shows as its tooltip (the hovered element's own, or its group's)
HOVERED = """sel => { const e = document.querySelector(sel); if (!e) return null;
  const r = e.getBoundingClientRect(); const x = r.left + r.width / 2, y = r.top + r.height / 2;
  let hit = document.elementFromPoint(x, y);
  while (hit && !(hit.querySelector && hit.querySelector(':scope > title'))) hit = hit.parentElement;
  return hit ? hit.querySelector(':scope > title').textContent : null; }"""
HEADINGS = "els => els.map(e => [e.textContent, e.getBoundingClientRect().top + window.scrollY])"


def hovers(page: Path, selectors: list[str], width: int = 1400) -> tuple[list[tuple[str, float]], list[str | None]]:
    """The page's ``h2`` headings with their top on the page, and the tooltip under the mouse over the first
    element of each selector (scrolled into view and hovered, as a reader would)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=shutil.which("chromium"), args=["--no-sandbox"])
        try:
            tab = browser.new_page(viewport={"width": width, "height": 900})
            tab.goto(page.resolve().as_uri(), wait_until="load")
            headings = [tuple(h) for h in tab.eval_on_selector_all("h2", HEADINGS)]
            tips = []
            for selector in selectors:
                tab.locator(selector).first.scroll_into_view_if_needed()
                tab.locator(selector).first.hover(force=True)
                tips.append(tab.evaluate(HOVERED, selector))
        finally:
            browser.close()
    return headings, tips


def main() -> None:
    """``abte run scenarios/disaster_rescue.xml --compare greedy`` into a temporary folder, then its
    report's screenshot into docs/report.png, in 256 colours (a page is mostly flat colour, so it reads
    the same at a fraction of the size), written beside it and then renamed over it."""
    from PIL import Image

    target = ROOT / "docs" / "report.png"
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "abte_dsl", "run", "scenarios/disaster_rescue.xml", "--compare",
                        "greedy", "--out", f"{tmp}/run"], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
        errors, _ = open_page(Path(tmp) / "run" / "report.html", Path(tmp) / "report.png")
        if errors:
            sys.exit("console errors: " + "; ".join(errors))
        staged = target.with_name(f".{target.name}.tmp")
        with Image.open(Path(tmp) / "report.png") as shot:
            shot.convert("RGB").quantize(256).save(staged, format="PNG", optimize=True)
        staged.replace(target)
    print(f"{target.relative_to(ROOT)}: {target.stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
