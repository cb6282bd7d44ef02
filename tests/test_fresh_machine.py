"""The suite on a fresh machine (README "make test"): what the README's two commands do not
install is not needed, and a test that needs it skips with one line that says how to get it."""

import os
import subprocess
import sys
from pathlib import Path

BROWSER_TESTS = Path(__file__).parent / "testbed" / "report" / "test_report_browser.py"


def test_without_a_system_chromium_the_browser_tests_skip_with_one_line():
    env = dict(os.environ, LCS_CHROMIUM="/nonexistent/chromium")
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",
                           str(BROWSER_TESTS)], env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    skipped = [line for line in done.stdout.splitlines() if line.startswith("SKIPPED")]
    assert len(skipped) == 3, done.stdout
    for line in skipped:
        assert "no Chromium at /nonexistent/chromium" in line
        assert "apt-get install chromium" in line
    assert "3 skipped" in done.stdout
