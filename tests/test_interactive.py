"""The offline 3D view of bridges; the slow tests draw it in headless Chromium."""

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import bridges as br
from bridges.interactive import BridgeViewer, bridge_viewer
from bridges.plot import ROLE_COLOURS

CHROMIUM = Path("/usr/bin/chromium")
needs_chromium = pytest.mark.skipif(
    not CHROMIUM.exists(),
    reason="headless Chromium is missing: install it with "
           "`apt-get update && apt-get install -y chromium` (Debian package chromium)")


@pytest.fixture(scope="module")
def packing_and_bridges():
    packing = br.datasets.jittered_fcc((3, 3, 3), 0.05, seed=1)
    return packing, br.find_bridges(packing, tol=0.02)


def _data(view: BridgeViewer) -> dict:
    text = re.search(r'<script type="application/json">(.*?)</script>', view.html, re.S)
    return json.loads(text.group(1))


def test_view_holds_the_bridges_inline_and_fetches_nothing(packing_and_bridges):
    packing, bs = packing_and_bridges
    largest = int(np.argmax(bs.sizes))
    view = bridge_viewer(packing, bs, selected=bs[largest], max_bridges=5)
    data = _data(view)
    assert view.bridges == 5 and len(data["bridges"]) == 5
    first = data["bridges"][0]
    assert first["member_ids"] == [int(g) for g in bs[largest].members]
    assert len(first["members"]) == bs[largest].size and len(first["base"]) == bs[largest].n_base
    assert data["colours"]["member"] == ROLE_COLOURS["member"]
    # no library, no CDN: nothing with a URL or a src attribute
    assert "http" not in view.html and "src=" not in view.html
    assert view._repr_html_() == view.html
    # the same input gives the same element id, so reports rebuild byte for byte
    assert bridge_viewer(packing, bs, selected=largest, max_bridges=5).html == view.html


def test_view_keeps_the_given_order_when_asked(packing_and_bridges):
    packing, bs = packing_and_bridges
    smallest_first = sorted(bs, key=lambda b: b.size)
    ids = [b["member_ids"] for b in
           _data(bridge_viewer(packing, smallest_first, order="given"))["bridges"]]
    assert ids == [[int(g) for g in b.members] for b in smallest_first]
    by_size = _data(bridge_viewer(packing, smallest_first))["bridges"]
    assert len(by_size[1]["members"]) == bs.sizes.max() > len(smallest_first[1].members)


def test_view_refuses_bad_input(packing_and_bridges):
    packing, bs = packing_and_bridges
    with pytest.raises(TypeError, match="Packing"):
        bridge_viewer("packing", bs)
    with pytest.raises(TypeError, match="Bridge"):
        bridge_viewer(packing, [1, 2])
    with pytest.raises(ValueError, match="no bridges"):
        bridge_viewer(packing, [])
    with pytest.raises(ValueError, match="selected"):
        bridge_viewer(packing, bs, selected=len(bs))
    with pytest.raises(ValueError, match="width"):
        bridge_viewer(packing, bs, width=0)
    with pytest.raises(ValueError, match="order"):
        bridge_viewer(packing, bs, order="random")


def _screenshot(page: Path, tmp_path: Path) -> np.ndarray:
    shot = tmp_path / "shot.png"
    profile = tmp_path / "profile"
    profile.mkdir()
    subprocess.run([str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu",
                    "--disable-quic", "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={profile}", f"--screenshot={shot}",
                    "--window-size=800,600", page.resolve().as_uri()],
                   check=True, capture_output=True, timeout=120)
    from PIL import Image

    return np.asarray(Image.open(shot).convert("RGB")).astype(int)


def _pixels_near(image: np.ndarray, colour: str, tolerance: int = 40) -> int:
    rgb = np.array([int(colour[k:k + 2], 16) for k in (1, 3, 5)])
    return int(np.sum(np.all(np.abs(image - rgb) <= tolerance, axis=-1)))


@pytest.mark.slow
@needs_chromium
def test_chromium_draws_the_bridge(packing_and_bridges, tmp_path):
    packing, bs = packing_and_bridges
    page = bridge_viewer(packing, bs, selected=int(np.argmax(bs.sizes))).save(
        tmp_path / "view.html")
    image = _screenshot(page, tmp_path)
    # the legend's swatches are 14 x 14 pixels: far more member-coloured pixels than that
    # means the spheres were drawn, i.e. the script ran
    assert _pixels_near(image, ROLE_COLOURS["member"]) > 2000
    # base particles are translucent: pale blue on white, beyond the legend's swatch
    bluish = np.sum(image[..., 2] - image[..., 0] > 40)
    assert bluish > 196 + 1000


@pytest.mark.slow
@needs_chromium
def test_the_view_survives_nbconvert(packing_and_bridges, tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbconvert = pytest.importorskip("nbconvert")
    packing, bs = packing_and_bridges
    view = bridge_viewer(packing, bs, selected=int(np.argmax(bs.sizes)))
    notebook = nbformat.v4.new_notebook()
    notebook.cells.append(nbformat.v4.new_code_cell(
        "view", outputs=[nbformat.v4.new_output("display_data",
                                                data={"text/html": view.html})]))
    body, _ = nbconvert.HTMLExporter().from_notebook_node(notebook)
    page = tmp_path / "report.html"
    page.write_text(body, encoding="utf-8")
    assert _pixels_near(_screenshot(page, tmp_path), ROLE_COLOURS["member"]) > 2000


