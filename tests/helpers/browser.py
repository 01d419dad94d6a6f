"""A real headless Chromium for the page tests: the npm package @sparticuz/chromium that `make setup`
installs into .browser/ (the binary is inside it, brotli-compressed; its executablePath() extracts it
once to the system temp dir), driven by playwright's Python API (shared/reference/browser.md)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BROWSER_DIR = ROOT / ".browser"
PACKAGE = "@sparticuz/chromium"
LAUNCH_ARGS = ["--no-sandbox", "--single-process", "--no-zygote", "--disable-gpu", "--headless=new"]


class BrowserUnavailable(RuntimeError):
    """The browser cannot start here; the message says why and what to run."""


def chromium_path() -> str:
    """The extracted Chromium binary (BrowserUnavailable naming the reason otherwise)."""
    if shutil.which("node") is None:
        raise BrowserUnavailable("node is not on PATH: the test browser comes from npm (make setup installs it)")
    if not (BROWSER_DIR / "node_modules" / PACKAGE / "package.json").is_file():
        raise BrowserUnavailable(f"{BROWSER_DIR}/node_modules/{PACKAGE} is missing: run `make setup` (make browser)")
    script = f"import('{PACKAGE}').then(async m => console.log(await m.default.executablePath()))"
    done = subprocess.run(["node", "-e", script], cwd=BROWSER_DIR, capture_output=True, text=True, timeout=120)
    path = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else ""
    if done.returncode != 0 or not os.access(path, os.X_OK):
        raise BrowserUnavailable(f"{PACKAGE} did not extract its binary (exit {done.returncode}): "
                                 f"{(done.stderr or done.stdout)[-800:]}")
    return path


def launch(playwright, attempts: int = 3):
    """playwright's chromium on the extracted binary. Started with --single-process (as the package's
    binary runs headless here) it now and then dies of a signal while it starts (SIGSEGV once in a
    fresh-clone run): a start killed by a signal is tried again, up to `attempts` starts, and the
    last one's error (with the browser's log) propagates. Any other error propagates at once."""
    import sys

    from playwright.sync_api import Error

    path = chromium_path()
    for k in range(1, attempts + 1):
        try:
            return playwright.chromium.launch(executable_path=path, args=LAUNCH_ARGS)
        except Error as exc:
            if k == attempts or "signal=SIG" not in str(exc):
                raise
            print(f"chromium start {k} of {attempts} died of a signal; starting it again", file=sys.stderr)
