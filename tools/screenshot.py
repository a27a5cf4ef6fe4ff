"""The README's screenshot: the live page at 1600x1000 with the impact view showing a
strike of the auto-hammer beside its P twin.

    .venv/bin/python tools/screenshot.py [--out docs/screenshot.png]

Starts `yanksim serve` on free ports, opens the page in Debian's headless Chromium,
closes viser's "Software WebGL" notice (true of a machine without a GPU, not of the
app), and waits for the scoreboard to have scored a few strikes before the picture.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from tools.launch import CHROMIUM, CHROMIUM_ARGS, start_server  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/screenshot.png")
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    s = start_server("--scenario", "nail")
    try:
        c = s.client
        c.put("/api/compare", json={"on": True})
        c.put("/api/operator", json={"kind": "hammer"})
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            pg = b.new_page(viewport={"width": 1600, "height": 1000})
            pg.goto(s.url + "/")
            frame = None
            deadline = time.monotonic() + 60
            while frame is None and time.monotonic() < deadline:
                frame = next((f for f in pg.frames[1:] if f.get_by_role("tab", name="Impact view").count()),
                             None)
                time.sleep(0.5)
            if frame is None:
                raise SystemExit("the panel never showed its Impact view tab")
            frame.get_by_role("tab", name="Impact view").click()
            frame.get_by_text("peak force [N]").wait_for(timeout=30_000)
            time.sleep(4.0)  # a few strikes scored
            for notice in frame.get_by_text("Software WebGL rendering detected").all():
                notice.locator("xpath=ancestor::div[contains(@class, 'Notification-root')][1]"
                               "//button").first.click()
            time.sleep(1.0)
            pg.screenshot(path=a.out, timeout=120_000)
            b.close()
        print(f"wrote {a.out}")
    finally:
        s.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
