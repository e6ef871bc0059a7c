"""The reports and the results index in a real headless browser (Debian's `chromium`).

Each page is loaded from a probe copy (same directory, so relative paths hold) whose
script records, once the page has loaded, every image's ``complete && naturalWidth > 0``
and every table's width against its container's and the page's; local links are checked
in Python; a screenshot is taken. Without chromium the tests that open a browser skip,
saying how to get one; where a browser is required (``CI=true``, as `.ci/run` sets and
installs chromium, or ``FIXEDTIME_REQUIRE_BROWSER=1``) they fail instead.
"""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import subprocess
from collections.abc import Mapping
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from fixedtime.report.claims import Claim, Summary, claims_frame  # noqa: E402
from fixedtime.report.document import INDEX_NAV, Document, png_size, thumb_size  # noqa: E402
from fixedtime.report.index import write_index, write_summary  # noqa: E402

WINDOW = (1280, 2000)
PROBE = """<script>
window.addEventListener("load", () => {
  const page = document.documentElement.clientWidth;
  const images = [...document.images].map((i) => ({
    src: i.getAttribute("src"), ok: i.complete && i.naturalWidth > 0}));
  const tables = [...document.querySelectorAll("table")].map((t) => {
    const box = t.parentElement.clientWidth;
    return {width: t.scrollWidth, container: box, page: page,
            overflows: t.scrollWidth > box + 1 || t.getBoundingClientRect().right > page + 1};
  });
  const out = document.createElement("pre");
  out.id = "probe";
  out.textContent = JSON.stringify({images, tables, pageWidth: page,
                                    scrollWidth: document.documentElement.scrollWidth});
  document.body.appendChild(out);
});
</script>"""


NO_BROWSER = "chromium not found: `apt-get install chromium` (Debian's headless browser)"


def browser_required(env: Mapping[str, str] = os.environ) -> bool:
    """A missing browser fails rather than skips: on CI (``CI=true``, as `.ci/run` runs,
    which installs chromium) or with ``FIXEDTIME_REQUIRE_BROWSER=1``."""
    return env.get("CI", "").lower() in ("true", "1") or env.get("FIXEDTIME_REQUIRE_BROWSER") == "1"


def chromium(env: Mapping[str, str] = os.environ) -> str:
    """The chromium executable; skips the test without one, fails if one is required."""
    exe = shutil.which("chromium")
    if exe is None:
        if browser_required(env):
            pytest.fail(f"{NO_BROWSER}; required here (CI=true or FIXEDTIME_REQUIRE_BROWSER=1)")
        pytest.skip(NO_BROWSER)
    return exe


def _headless(*args: str) -> subprocess.CompletedProcess:
    w, h = WINDOW
    cmd = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    cmd += [f"--window-size={w},{h}", "--virtual-time-budget=5000", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True)


def probe(page: Path) -> dict:
    """What the probe script saw on ``page`` after load."""
    copy = page.with_name(f".probe-{page.name}")
    copy.write_text(page.read_text().replace("</body>", PROBE + "</body>"))
    try:
        dom = _headless("--dump-dom", copy.resolve().as_uri()).stdout
    finally:
        copy.unlink()
    m = re.search(r'<pre id="probe">(.*?)</pre>', dom, re.S)
    assert m, f"the probe did not run on {page}: {dom[:300]}"
    return json.loads(html.unescape(m.group(1)))


def screenshot(page: Path, png: Path) -> Path:
    png.parent.mkdir(parents=True, exist_ok=True)
    _headless(f"--screenshot={png.resolve()}", page.resolve().as_uri())
    return png


class _Refs(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.refs: list[str] = []

    def handle_starttag(self, tag: str, attrs: list) -> None:
        self.refs += [v for k, v in attrs if k in ("href", "src") and v]


def broken_links(page: Path) -> list[str]:
    """Local href/src (HTML) or link targets (Markdown) of ``page`` that are not files."""
    if page.suffix == ".md":
        refs = re.findall(r"\]\(([^)\s]+)\)", page.read_text())
    else:
        parser = _Refs()
        parser.feed(page.read_text())
        refs = parser.refs
    local = [r for r in refs if not urlparse(r).scheme and not r.startswith("#")]
    return [r for r in local if not (page.parent / unquote(r.split("#")[0])).is_file()]


def check_page(page: Path) -> dict:
    """Every image loaded, no table wider than its box or the page, no broken local link."""
    assert not broken_links(page), (page, broken_links(page))
    seen = probe(page)
    assert seen["images"] and all(i["ok"] for i in seen["images"]), seen["images"]
    assert not [t for t in seen["tables"] if t["overflows"]], seen["tables"]
    assert seen["scrollWidth"] <= seen["pageWidth"], seen
    return seen


# ----------------------------------------------------------------------------- skip or fail
@pytest.mark.parametrize(
    ("env", "required"),
    [
        ({}, False),
        ({"CI": "true"}, True),
        ({"CI": "1"}, True),
        ({"CI": "false"}, False),
        ({"FIXEDTIME_REQUIRE_BROWSER": "1"}, True),
        ({"FIXEDTIME_REQUIRE_BROWSER": "0"}, False),
    ],
)
def test_a_missing_browser_skips_unless_one_is_required(monkeypatch, env, required):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    outcomes = (pytest.fail.Exception, pytest.skip.Exception)
    with pytest.raises(outcomes, match=r"apt-get install chromium") as caught:
        chromium(env)
    assert type(caught.value) is outcomes[0 if required else 1]  # fail, or skip
    monkeypatch.setattr(shutil, "which", lambda name: f"/usr/bin/{name}")
    assert chromium(env) == "/usr/bin/chromium"


# ----------------------------------------------------------------------------- a tiny tree
def _figure(path: Path, k: int) -> None:
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1, 2], [0, k, 1])
    fig.savefig(path, dpi=60)
    plt.close(fig)


def tiny_tree(root: Path) -> Path:
    """One paper (arm-admittance) built with the real Document and index code."""
    out = root / "arm-admittance"
    (out / "runs" / "fig2" / "nsft").mkdir(parents=True)
    (out / "runs" / "fig2" / "nsft" / "run.json").write_text(
        json.dumps({"scenario": "arm-admittance/fig2", "controller": "nsft",
                    "exit": {"status": "completed"}, "wall_time_s": 1.25})
    )  # fmt: skip
    for k in (2, 3, 10):
        _figure(out / f"fig{k}.png", k)
    claims = [
        Claim(claim="A claim that holds", source="Sec. 1", ours=0.5, published=1.0, holds=True,
              unit="s"),
        Claim(claim="A claim that does not hold, with a long note", source="Sec. 2", ours=2.0,
              published=1.0, holds=False, unit="s",
              note="x" * 300),
        Claim(claim="A claim without a verdict", source="Sec. 3", ours="words",
              published="more words"),
    ]  # fmt: skip
    doc = Document("Reproduction: a tiny paper", nav=INDEX_NAV)
    doc.heading("Claims")
    doc.table(claims_frame(claims))
    doc.heading("A wide table")
    doc.table(
        pd.DataFrame({f"column {i} with a long name": ["/a/long/path/" * 8] for i in range(14)})
    )
    for k in (2, 3, 10):
        doc.image(f"fig{k}.png", f"Fig. {k}")
    doc.write(out)
    write_summary(
        out,
        "arm-admittance",
        Summary(paper="manipulator-admittance-rbfnn", claims=claims, out_dir=out),
        3.5,
        "simulate",
    )
    write_index(root)
    return out


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    root = tmp_path_factory.mktemp("results")
    tiny_tree(root)
    return root


def test_index_and_report_load_fit_and_link(tree):
    index = check_page(tree / "index.html")
    assert len(index["images"]) == 3  # the thumbnails
    assert len(index["tables"]) == 3  # overview, bounds, run times
    report = check_page(tree / "arm-admittance" / "report.html")
    assert len(report["images"]) == 3 and len(report["tables"]) == 2
    for md in (tree / "index.md", tree / "arm-admittance" / "report.md"):
        assert not broken_links(md), md
    text = (tree / "index.html").read_text()
    assert (
        'href="arm-admittance/report.html"' in text
        and "../index.html" in (tree / "arm-admittance" / "report.html").read_text()
    )
    assert "A claim that does not hold, with a long note (Sec. 2)" in text
    assert "1 held, 1 not held, 1 n/a" in text


def test_thumbnails_have_their_figure_aspect(tree):
    text = (tree / "index.html").read_text()
    w, h = png_size(tree / "arm-admittance" / "fig2.png")  # 240 x 180 px: 4 x 3 in at 60 dpi
    assert (w, h) == (240, 180) and f'width="{w}" height="{h}"' in text
    assert thumb_size((840, 1200)) == (126, 180) and thumb_size((1200, 300)) == (240, 60)


def test_screenshot(tree):
    png = screenshot(tree / "index.html", tree / "index.png")
    assert png_size(png) == WINDOW


def test_a_broken_page_is_detected(tmp_path):
    page = tmp_path / "bad.html"
    page.write_text(
        "<!DOCTYPE html><html><body><img src='missing.png' width='10' height='10'>"
        "<a href='nowhere.html'>x</a><div><table style='width:3000px'><tr><td>wide</td></tr>"
        "</table></div></body></html>"
    )
    assert broken_links(page) == ["missing.png", "nowhere.html"]
    seen = probe(page)
    assert [i["ok"] for i in seen["images"]] == [False]
    assert [t["overflows"] for t in seen["tables"]] == [True]
    with pytest.raises(AssertionError):
        check_page(page)


# ----------------------------------------------------------------------------- the real thing
@pytest.mark.slow
def test_reproduced_reports_in_the_browser(tmp_path):
    """A real reproduction (arm-admittance, the fastest), its re-render from the saved runs,
    every page in the browser; screenshots for the docs land in results/screenshots/."""
    from fixedtime.report.reproduce import reproduce_paper

    reproduce_paper("arm-admittance", tmp_path / "arm-admittance")
    write_index(tmp_path)
    first = (tmp_path / "arm-admittance" / "report.md").read_text()
    reproduce_paper("arm-admittance", tmp_path / "arm-admittance", mode="replay")
    write_index(tmp_path)
    assert (tmp_path / "arm-admittance" / "report.md").read_text() == first
    from fixedtime.report.arm_admittance import PAPER

    summary = json.loads((tmp_path / "arm-admittance" / "summary.json").read_text())
    n_runs = PAPER.n_runs(summary["claims_trials"])
    assert len(summary["runs"]) == n_runs and summary["mode"] == "replay"  # the progress total
    assert summary["reproduce_wall_s"] > summary["render_wall_s"] > 0
    for page in (tmp_path / "index.html", tmp_path / "arm-admittance" / "report.html"):
        check_page(page)
    shots = Path(__file__).resolve().parents[1] / "results" / "screenshots"
    assert png_size(screenshot(tmp_path / "index.html", shots / "index.png")) == WINDOW
    report = screenshot(tmp_path / "arm-admittance" / "report.html", shots / "arm-report.png")
    assert png_size(report) == WINDOW
