"""Headless Chromium for tests and benchmarks (Debian's ``chromium`` and ``chromedriver``, via Selenium).

WebGL runs on SwiftShader; every host but localhost resolves to nothing, so a page that tried the
network would fail loudly; the performance log lists every request the page made anyway.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"

FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
         "--disable-background-networking", "--no-first-run", "--use-angle=swiftshader",
         "--enable-unsafe-swiftshader", "--disable-component-update", "--disable-sync",
         "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1, EXCLUDE localhost")


def available() -> str | None:
    """None when Chromium, chromedriver and selenium are present, else what is missing."""
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not Path(p).exists() and not shutil.which(Path(p).name)]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("the selenium package")
    return ", ".join(missing) or None


@contextlib.contextmanager
def chromium(width: int = 1000, height: int = 800) -> Iterator[Any]:
    """A Selenium WebDriver on headless Chromium with browser and network logging; quit on exit."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="ringseg-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = shutil.which("chromium") or CHROMIUM
    for f in FLAGS:
        opts.add_argument(f)
    opts.add_argument(f"--window-size={width},{height}")
    opts.add_argument(f"--user-data-dir={profile}")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    service = Service(executable_path=shutil.which("chromedriver") or CHROMEDRIVER)
    driver = webdriver.Chrome(service=service, options=opts)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def wait_ready(driver: Any, timeout_s: float = 30.0) -> dict[str, Any]:
    """Wait until ``#ringseg-state`` says ready; return the state."""
    from selenium.webdriver.support.ui import WebDriverWait

    def state(d):
        try:
            s = json.loads(d.find_element("id", "ringseg-state").get_attribute("textContent"))
        except Exception:
            return False
        return s if s.get("ready") and s.get("ready_ms") is not None else False

    return WebDriverWait(driver, timeout_s, poll_frequency=0.05).until(state)


def requests_made(driver: Any, document: str | None = None) -> list[str]:
    """URLs of the requests sent since the last call (performance log), for pages of ``document`` only.

    ``document`` is a page URL (its ``#`` part ignored); None keeps every request.
    """
    urls = []
    doc = document.split("#")[0] if document else None
    for entry in driver.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg.get("method") == "Network.requestWillBeSent":
            p = msg["params"]
            if doc is None or str(p.get("documentURL", "")).split("#")[0] == doc:
                urls.append(p["request"]["url"])
    return urls


def console_errors(driver: Any) -> list[str]:
    """Console messages of level SEVERE (errors, uncaught exceptions, CSP violations) since the last call."""
    return [e["message"] for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
