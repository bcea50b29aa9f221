"""`fjr report` on the built-in robot with a tiny study: the files, a self-contained page,
and a headless-Chromium screenshot showing that the page renders and its figures load."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from repo_paths import REPO

from fjr_symbolic.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report")
    assert main(["report", "--study", str(REPO / "tuning" / "tiny_2dof.toml"), "--out", str(out)]) == 0
    return out


def test_report_files_and_sections(report_dir):
    md = (report_dir / "report.md").read_text()
    for title in ("The robot and its assumptions", "Verification of the stability proof", "Table 1 - case 1",
                  "Table 3 - case 2", "Beside what practitioners use", "Where pbc_lse is best", "Gain tuning", "certified decay", "The generated C controller",
                  "Cortex-M4F", "How long each stage took"):
        assert title in md, title
    figs = re.findall(r"\(fig_(\w+)\.png\)", md)
    assert len(figs) >= 10 and all((report_dir / f"fig_{f}.png").exists() for f in figs)
    assert (report_dir / "tuned_gains.toml").exists()


def test_html_is_self_contained(report_dir):
    page = (report_dir / "index.html").read_text()
    sources = re.findall(r"src='([^']*)'", page)
    assert len(sources) >= 10 and all(s.startswith("data:image/png;base64,") for s in sources)
    assert "<link" not in page and "http://" not in page and "https://" not in page


def _screenshot(html: Path, png: Path, profile: Path) -> np.ndarray:
    subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                    "--disable-background-networking", "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={profile}", f"--screenshot={png}", "--window-size=1200,12000",
                    html.as_uri()], capture_output=True, timeout=120, check=True)
    import matplotlib.image as mpimg
    return mpimg.imread(png)[..., :3]


def _coloured_pixels(img: np.ndarray) -> int:
    """Pixels of saturated colour: the plot lines (the page's text and tables are grey)."""
    return int(np.count_nonzero(img.max(axis=2) - img.min(axis=2) > 0.35))


@pytest.mark.needs_chromium
def test_page_renders_with_its_images_in_headless_chromium(report_dir, tmp_path):
    img = _screenshot(report_dir / "index.html", tmp_path / "page.png", tmp_path / "profile")
    assert img.shape[0] >= 1000
    assert np.mean(img) < 0.999  # not a blank page
    with_images = _coloured_pixels(img)
    # the same page with its images broken must lose the colour: the check can fail
    broken = tmp_path / "broken.html"
    broken.write_text(re.sub(r"data:image/png;base64,[^']*", "data:image/png;base64,AAAA",
                             (report_dir / "index.html").read_text()))
    without = _coloured_pixels(_screenshot(broken, tmp_path / "broken.png", tmp_path / "profile2"))
    assert with_images > 20 * max(without, 1000), (with_images, without)


def test_markdown_blocks_of_the_text_reports():
    from fjr_symbolic.report.document import Paragraph, Table, markdown_blocks
    blocks = markdown_blocks("## law\nfirst line\nsecond line\n\n| a | b |\n|---|---|\n| 1 | 2 |\nafter")
    assert blocks == [Paragraph("law"), Paragraph("first line"), Paragraph("second line"),
                      Table(("a", "b"), (("1", "2"),)), Paragraph("after")]
