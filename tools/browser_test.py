#!/usr/bin/env python3
"""Drives a real headless Chromium over a sweep's report.html (CI runs it on the default sweep).

    apt-get install -y chromium chromium-driver      # Debian's Chromium and ChromeDriver
    python3 -m pip install selenium
    python3 tools/browser_test.py results/default/report.html

Checks, each a failure with a message if it does not hold:
  * the page loads from file:// with no console errors (Chromium's SEVERE log entries);
  * every <img> decodes (complete and naturalWidth > 0): the error figure, the hands x grasps
    figure and one key-frame strip per trial that has a log;
  * the trial table has one row per trial of trials.csv beside the page;
  * sorting by position error orders the rows by it (ascending, then descending; unscored last);
  * the filter shows exactly the trials whose row text contains every word;
  * clicking a trial id opens its details, which show the replay command;
  * the page makes no network request (everything is inline).
"""
import csv
import os
import sys

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By


def fail(msg):
    print(f"browser test FAILED: {msg}", file=sys.stderr)
    sys.exit(1)


def main():
    if len(sys.argv) != 2:
        fail("usage: browser_test.py REPORT.html")
    page = os.path.abspath(sys.argv[1])
    if not os.path.isfile(page):
        fail(f"{page}: no such file")
    with open(os.path.join(os.path.dirname(page), "trials.csv"), newline="") as f:
        trials = list(csv.DictReader(f))
    opts = webdriver.ChromeOptions()
    opts.binary_location = os.environ.get("CHROMIUM", "/usr/bin/chromium")
    for a in [
        "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--window-size=1400,1000",
    ]:
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    service = Service(executable_path=os.environ.get("CHROMEDRIVER", "/usr/bin/chromedriver"))
    d = webdriver.Chrome(options=opts, service=service)
    try:
        d.get("file://" + page)
        d.implicitly_wait(2)
        state = d.execute_script("return document.readyState")
        if state != "complete":
            fail(f"page not loaded: readyState {state}")
        errors = [e for e in d.get_log("browser") if e.get("level") == "SEVERE"]
        if errors:
            fail(f"console errors: {errors}")

        # Images.
        imgs = d.execute_script(
            "return Array.from(document.images).map(i => [i.id || i.className, i.complete, i.naturalWidth, i.alt])")
        broken = [i for i in imgs if not i[1] or i[2] == 0]
        if broken:
            fail(f"{len(broken)} of {len(imgs)} images do not decode: {broken[:3]}")
        ids = {i[0] for i in imgs}
        for want in ["errors", "fig2"]:
            if want not in ids:
                fail(f"no image #{want} on the page")
        strips = sum(1 for i in imgs if i[0] == "strip")
        if strips != len(trials):
            fail(f"{strips} key-frame strips for {len(trials)} trials (the sweep wrote a log per trial)")

        # One row per trial.
        rows = d.find_elements(By.CSS_SELECTOR, "#trials tbody tr")
        if len(rows) != len(trials):
            fail(f"trial table has {len(rows)} rows, trials.csv {len(trials)}")
        got_ids = sorted(r.find_elements(By.TAG_NAME, "td")[1].text for r in rows)
        want_ids = sorted(t["id"] for t in trials)
        if got_ids != want_ids:
            fail("trial table ids differ from trials.csv")

        # Sorting by position error.
        heads = d.find_elements(By.CSS_SELECTOR, "#trials thead th button")
        col = next(i for i, h in enumerate(heads) if h.text.startswith("position error"))

        def column():
            vals = d.execute_script(
                f"return Array.from(document.querySelectorAll('#trials tbody tr')).map(r => r.cells[{col}].getAttribute('data-v'))")
            return [float(v) if v else None for v in vals]

        for order in ["ascending", "descending"]:
            heads[col].click()
            vals = column()
            scored = [v for v in vals if v is not None]
            if vals[: len(scored)] != scored:
                fail(f"{order} sort: unscored trials are not last: {vals}")
            want = sorted(scored, reverse=(order == "descending"))
            if scored != want:
                fail(f"{order} sort by position error does not order the rows: {scored[:8]}...")
            n_scored = sum(1 for t in trials if t["position_error_mm"] not in ("", None))
            if len(scored) != n_scored:
                fail(f"{len(scored)} rows with a position error, trials.csv has {n_scored}")
        print(f"sorted {len(rows)} rows by position error both ways ({len(scored)} scored, unscored last)")

        # Filter.
        box = d.find_element(By.ID, "filter")
        box.send_keys("karlsruhe pinch")
        shown = [r for r in d.find_elements(By.CSS_SELECTOR, "#trials tbody tr") if r.is_displayed()]
        want = [t for t in trials if t["hand"] == "karlsruhe" and "pinch" in t["id"]]
        if len(shown) != len(want) or not all("karlsruhe" in r.text and "pinch" in r.text.lower() for r in shown):
            fail(f"filter 'karlsruhe pinch' shows {len(shown)} rows, expected {len(want)}")
        if d.find_element(By.ID, "shown").text != str(len(want)):
            fail("the shown-rows counter does not match the filter")
        box.clear()
        d.execute_script("document.getElementById('filter').dispatchEvent(new Event('input'))")

        # A trial's details, in two clicks from the table.
        first = d.find_elements(By.CSS_SELECTOR, "#trials tbody tr")[0]
        link = first.find_element(By.TAG_NAME, "a")
        target = link.get_attribute("href").split("#", 1)[1]
        link.click()
        det = d.find_element(By.ID, target)
        if det.get_attribute("open") is None:
            fail(f"clicking {link.text} did not open #{target}")
        if "graspmap replay logs/" not in det.text or "--verify" not in det.text:
            fail(f"#{target} does not show the replay command: {det.text[:200]}")
        strip = det.find_element(By.CSS_SELECTOR, "img.strip")
        if not strip.is_displayed() or d.execute_script("return arguments[0].naturalWidth", strip) == 0:
            fail(f"#{target}: key-frame strip not shown")

        # Offline: no request left the page.
        net = [e for e in d.get_log("performance") if '"Network.requestWillBeSent"' in e["message"]
               and ('"url":"http' in e["message"])]
        if net:
            fail(f"the page requested {len(net)} network resources: {net[0]['message'][:200]}")
        errors = [e for e in d.get_log("browser") if e.get("level") == "SEVERE"]
        if errors:
            fail(f"console errors after interaction: {errors}")
        print(f"browser test passed: {page}: {len(imgs)} images decode, {len(rows)} trial rows, "
              f"sort, filter and details work, no console errors, no network")
    finally:
        d.quit()


if __name__ == "__main__":
    main()
