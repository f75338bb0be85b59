"""Screenshots of built book pages in headless Chromium, and what runs past the text column.

Not a benchmark: a check of the book as a reader sees it at a given window width. For each
page it loads the HTML in headless Chromium (over the DevTools protocol, so that it can measure
the laid-out page), lists every element of the article that needs sideways scrolling or sticks
out of the text column (a wide table, a printed line, a code line, an equation) and every
equation MathJax could not typeset, and saves a screenshot of ``--height`` CSS pixels from
``--top`` down (the top of the page by default) as OUT_DIR/PAGE.png.

    python bench/screenshots.py BUILD/_build/html OUT_DIR [--width 1280] [--height 2400]
        [--top 0] [--pages notebooks/08_findings.html ...] [--chromium chromium]

Prints one line per page (its height, the width of its text column and how many elements it
lists) and one per element (where: code, output or text; scrolls, sticks out or math error; by
how many pixels; tag, classes and the start of its text); exits 1 when it lists any. Needs
Chromium (Debian: ``apt-get install chromium``), ``websocket-client`` (installed with Jupyter)
and Pillow (with matplotlib).
"""

from __future__ import annotations

import argparse
import base64
import io
import json
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import websocket
from PIL import Image

# Elements of the article that scroll sideways, or whose right edge passes the article's.
OVERFLOW_JS = r"""
(() => {
  const article = document.querySelector('article.bd-article') || document.querySelector('main');
  const right = article.getBoundingClientRect().right;
  const clips = a => ['auto', 'scroll', 'hidden'].includes(getComputedStyle(a).overflowX);
  const scrolls = a => a.scrollWidth > a.clientWidth + 1 &&
    ['auto', 'scroll'].includes(getComputedStyle(a).overflowX);
  const found = [];
  for (const el of article.querySelectorAll('*')) {
    const style = getComputedStyle(el);
    if (style.display === 'none' || style.visibility === 'hidden') continue;
    if (el.closest('details:not([open])')) continue;  // a collapsed cell is not seen
    const box = el.getBoundingClientRect();
    if (box.width === 0 || box.height === 0) continue;
    // An element inside one that scrolls (or clips) is reported through that ancestor.
    const ancestors = [];
    for (let a = el.parentElement; a && a !== article; a = a.parentElement) ancestors.push(a);
    let kind = null;
    if (scrolls(el) && !ancestors.some(scrolls)) kind = 'scrolls';
    else if (box.right > right + 1 && !ancestors.some(clips)) kind = 'sticks out';
    if (kind) {
      found.push({
        tag: el.tagName.toLowerCase(),
        cls: (el.className && el.className.baseVal === undefined ? el.className : '')
          .toString().slice(0, 60),
        by: Math.round(kind === 'scrolls' ? el.scrollWidth - el.clientWidth : box.right - right),
        kind: kind,
        where: el.closest('.cell_input') ? 'code' : el.closest('.cell_output') ? 'output' : 'text',
        top: Math.round(box.top + window.scrollY),
        text: (el.innerText || '').trim().replace(/\s+/g, ' ').slice(0, 80),
      });
    }
  }
  // An equation MathJax could not typeset (shown as a red error box) is reported too.
  for (const el of article.querySelectorAll('mjx-merror')) {
    const box = el.getBoundingClientRect();
    found.push({tag: 'mjx-merror', cls: '', by: 0, kind: 'math error', where: 'text',
      top: Math.round(box.top + window.scrollY),
      text: (el.getAttribute('data-mjx-error') || el.textContent || '').slice(0, 80)});
  }
  return found;
})()
"""

COLUMN_JS = """Math.round((document.querySelector('article.bd-article') ||
  document.querySelector('main')).getBoundingClientRect().width)"""


class Page:
    """One Chromium tab driven over the DevTools protocol."""

    def __init__(self, ws_url: str):
        self.ws = websocket.create_connection(ws_url, timeout=120, suppress_origin=True)
        self.next_id = 0

    def call(self, method: str, **params):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            message = json.loads(self.ws.recv())
            if message.get("id") == self.next_id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message["result"]

    def wait_for(self, event: str, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if json.loads(self.ws.recv()).get("method") == event:
                return
        raise TimeoutError(event)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("html", type=Path, help="the built book's html folder")
    parser.add_argument("out", type=Path, help="folder for the screenshots")
    parser.add_argument("--width", type=int, default=1280, help="window width, CSS pixels")
    parser.add_argument("--height", type=int, default=2400, help="screenshot height, CSS pixels")
    parser.add_argument("--top", type=int, default=0, help="screenshot from this far down")
    parser.add_argument("--pages", nargs="*", help="pages relative to html (default: chapters)")
    parser.add_argument("--chromium", default="chromium", help="the Chromium executable")
    parser.add_argument("--port", type=int, default=9333)
    args = parser.parse_args(argv)
    pages = args.pages or sorted(
        str(p.relative_to(args.html)) for p in (args.html / "notebooks").glob("*.html")
    )
    args.out.mkdir(parents=True, exist_ok=True)
    profile = tempfile.mkdtemp(prefix="chromium-profile-")
    browser = subprocess.Popen(
        [
            args.chromium,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            f"--remote-debugging-port={args.port}",
            f"--user-data-dir={profile}",
            f"--window-size={args.width},1000",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    overflowing = 0
    try:
        for _ in range(100):
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{args.port}/json/list") as r:
                    targets = [t for t in json.load(r) if t["type"] == "page"]
                break
            except OSError:
                time.sleep(0.2)
        else:
            raise RuntimeError("Chromium did not start")
        tab = Page(targets[0]["webSocketDebuggerUrl"])
        tab.call("Page.enable")
        tab.call(
            "Emulation.setDeviceMetricsOverride",
            width=args.width,
            height=1000,
            deviceScaleFactor=1,
            mobile=False,
        )
        for page in pages:
            tab.call("Page.navigate", url=(args.html / page).resolve().as_uri())
            tab.wait_for("Page.loadEventFired")
            time.sleep(2)  # MathJax typesets after the load event
            found = tab.call("Runtime.evaluate", expression=OVERFLOW_JS, returnByValue=True)
            found = found["result"]["value"]
            size = tab.call("Page.getLayoutMetrics")["cssContentSize"]
            column = tab.call("Runtime.evaluate", expression=COLUMN_JS, returnByValue=True)
            print(
                f"{page}: {int(size['height'])} px high, text column "
                f"{column['result']['value']} px wide, {len(found)} listed"
            )
            for f in found:
                print(
                    f"  {f['where']} {f['kind']} by {f['by']} px at y={f['top']}: "
                    f"<{f['tag']} {f['cls']}> "
                    f"{f['text']!r}"
                )
            overflowing += len(found)
            # Chromium lays a page out anew for a clip that starts below the first screen, so
            # the shot is always taken from the top and cut here.
            bottom = min(args.top + args.height, int(size["height"]))
            shot = tab.call(
                "Page.captureScreenshot",
                format="png",
                captureBeyondViewport=True,
                clip={"x": 0, "y": 0, "width": args.width, "height": bottom, "scale": 1},
            )
            image = Image.open(io.BytesIO(base64.b64decode(shot["data"])))
            image = image.crop((0, min(args.top, bottom - 1), args.width, bottom))
            image.save(args.out / (Path(page).stem + ".png"), optimize=True)
    finally:
        browser.terminate()
        browser.wait(timeout=30)
        shutil.rmtree(profile, ignore_errors=True)
    return 1 if overflowing else 0


if __name__ == "__main__":
    sys.exit(main())
