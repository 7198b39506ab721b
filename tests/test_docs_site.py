"""The built documentation site, as a person sees it: headless Chromium renders the index and an
environment page, and the screenshots are not blank.

Needs a built site (``python -m sphinx -W --keep-going -b html docs docs/_build/html``) and a
``chromium`` on the PATH (Debian: ``apt-get install chromium``); skips cleanly without either.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / "docs" / "_build" / "html"
BROWSER = shutil.which("chromium") or shutil.which("chromium-browser")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not (SITE / "index.html").exists(), reason="docs site not built"),
    pytest.mark.skipif(BROWSER is None, reason="chromium not installed"),
]


def screenshot(page: str, path: Path) -> np.ndarray:
    from PIL import Image

    subprocess.run([BROWSER, "--headless", "--no-sandbox", "--disable-gpu",
                    "--disable-background-networking", "--disable-component-update",
                    "--disable-sync", "--no-first-run", "--window-size=1280,2000",
                    f"--screenshot={path}", (SITE / page).as_uri()],
                   check=True, capture_output=True, timeout=120)
    return np.asarray(Image.open(path).convert("RGB"))


@pytest.mark.parametrize("page", ["index.html", "environments/paper.html"])
def test_page_renders(tmp_path, page):
    image = screenshot(page, tmp_path / "page.png")
    assert image.shape[:2] == (2000, 1280)
    # A rendered page has text, tables and a figure: many distinct colours, not a blank canvas.
    colours = np.unique(image.reshape(-1, 3)[::7], axis=0)
    assert len(colours) > 50


def test_environment_page_has_its_generated_tables_and_gif():
    html = (SITE / "environments" / "paper.html").read_text(encoding="utf-8")
    assert html.count('class="afe-generated') >= 6
    assert "own_velocity" in html and "reward_formation_leader" in html
    assert (SITE / "_images" / "paper-homogeneous.gif").exists()
