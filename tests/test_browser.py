"""report.html in a real browser (Debian's headless Chromium) at 1000 px, every <details> open.

The page is copied with a small script appended that opens every <details>, measures the
layout and writes its findings as JSON into the DOM; Chromium's ``--dump-dom`` returns it.
Checks: no element wider than the viewport, no box that clips or scrolls sideways, no MathML
error, every claim link of the findings resolves.  A screenshot of the first screen is
written to the test's tmp folder.
"""

from __future__ import annotations

import html as _html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

WIDTH = 1000
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync")

_PROBE = """
<script>
(function () {
  document.querySelectorAll('details').forEach(d => { d.open = true; });
  const vw = document.documentElement.clientWidth;
  const wide = [], clip = [];
  const name = el => el.tagName.toLowerCase() + (el.id ? '#' + el.id : '') +
      (el.className && el.className.baseVal === undefined ? '.' + el.className : '');
  for (const el of document.body.querySelectorAll('*')) {
    if (el.closest('svg') && el.tagName.toLowerCase() !== 'svg') continue;
    if (el.id === 'hsea-probe') continue;
    const r = el.getBoundingClientRect();
    if (r.width > 0 && (r.right > vw + 1 || r.left < -1)) wide.push([name(el), r.left, r.right]);
    const st = getComputedStyle(el);
    if (st.overflowX !== 'visible' && el.scrollWidth > el.clientWidth + 1)
      clip.push([name(el), el.scrollWidth, el.clientWidth, st.overflowX]);
  }
  const merror = document.querySelectorAll('math merror').length;
  const nmath = document.querySelectorAll('math').length;
  const links = [...document.querySelectorAll('ol.findings a')].map(a => a.getAttribute('href'));
  const broken = links.filter(h => !h.startsWith('#') || !document.getElementById(h.slice(1)));
  const out = {vw, wide: wide.slice(0, 40), n_wide: wide.length, clip: clip.slice(0, 40),
               n_clip: clip.length, merror, nmath, links, broken,
               height: document.documentElement.scrollHeight};
  const pre = document.createElement('pre');
  pre.id = 'hsea-probe';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
})();
</script>
"""


def chromium() -> str | None:
    """The Chromium binary, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _run(browser: str, tmp: Path, *args: str) -> subprocess.CompletedProcess:
    profile = tmp / f"profile-{len(list(tmp.glob('profile-*')))}"
    profile.mkdir()
    return subprocess.run([browser, *FLAGS, f"--user-data-dir={profile}", *args],
                          capture_output=True, text=True, timeout=180, check=False)


def probe(browser: str, html_path: Path, tmp: Path) -> dict:
    """Layout measurements of ``html_path`` at WIDTH px with every <details> open."""
    page = tmp / "probe.html"
    raw = html_path.read_text(encoding="utf-8")
    page.write_text(raw.replace("</body>", _PROBE + "</body>"), encoding="utf-8")
    res = _run(browser, tmp, f"--window-size={WIDTH},900", "--virtual-time-budget=10000",
               "--dump-dom", page.as_uri())
    m = re.search(r'<pre id="hsea-probe">(.*?)</pre>', res.stdout, re.DOTALL)
    assert m, f"no probe result from chromium: {res.stderr[-2000:]}"
    return json.loads(_html.unescape(m.group(1)))


@pytest.fixture(scope="module")
def browser():
    path = chromium()
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("CI: chromium is not installed (.ci/run installs it)")
        pytest.skip("no chromium binary (outside CI)")
    return path


def test_report_in_chromium_at_1000px(report, browser, tmp_path):
    r = probe(browser, report / "report.html", tmp_path)
    assert r["vw"] <= WIDTH
    assert r["n_wide"] == 0, f"{r['n_wide']} elements wider than the viewport: {r['wide']}"
    assert r["n_clip"] == 0, f"{r['n_clip']} boxes clip or scroll sideways: {r['clip']}"
    assert r["nmath"] > 0 and r["merror"] == 0, (r["nmath"], r["merror"])
    summary = json.loads((report / "summary.json").read_text(encoding="utf-8"))
    ids = {f"#claim-{c['id']}" for c in summary["claims"]}
    assert r["links"] and set(r["links"]) <= ids, set(r["links"]) - ids
    assert r["broken"] == []
    shot = tmp_path / "first-screen.png"
    _run(browser, tmp_path, f"--window-size={WIDTH},1000", f"--screenshot={shot}",
         (report / "report.html").as_uri())
    assert shot.stat().st_size > 10_000, "the screenshot of the first screen is empty"
