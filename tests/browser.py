"""Headless Chromium (Debian's ``chromium`` and ``chromium-driver``) driven by Selenium.

Selenium talks to Debian's own chromedriver, which matches the installed Chromium's
version exactly; nothing is downloaded (a browser download would fail on this machine).
``.ci/run`` installs both packages. :class:`BrowserUnavailable` says why a browser could
not be had, so a test can skip with that reason.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

CHROMIUM = os.environ.get("HERDTEAM_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = (
    os.environ.get("HERDTEAM_CHROMEDRIVER")
    or shutil.which("chromedriver")
    or "/usr/bin/chromedriver"
)
FLAGS = (
    "--headless",
    "--no-sandbox",  # CI runs as root
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


class BrowserUnavailable(Exception):
    """No usable headless Chromium here (the message says what is missing)."""


def start_chromium(profile: Path, width: int = 1400, height: int = 1000) -> Any:
    """A Selenium WebDriver on a fresh headless Chromium with its own profile folder."""
    try:
        from selenium import webdriver
        from selenium.common.exceptions import WebDriverException
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        raise BrowserUnavailable("selenium is not installed (pip install -e '.[test]')") from None
    for path in (CHROMIUM, CHROMEDRIVER):
        if not Path(path).exists():
            raise BrowserUnavailable(
                f"{path} not found: apt-get install -y chromium chromium-driver (.ci/run does)"
            )
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--window-size={width},{height}", f"--user-data-dir={profile}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    try:
        return webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    except WebDriverException as exc:
        first = (exc.msg or str(exc)).strip().splitlines()[0] if (exc.msg or str(exc)) else ""
        raise BrowserUnavailable(f"headless Chromium did not start: {first}") from None
