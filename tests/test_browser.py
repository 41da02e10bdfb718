"""JupyterLab in headless Chromium: the quickstart notebook runs, the pythreejs canvas draws the mesh, a
slider moved in the browser changes the view, and the panel's Run button works; the seamless (RESCH) scene
draws ``Y^c``, its singularities and the seams, its layer check boxes change the picture, and the panel's
fabric pieces tab shows both sides of every seam.

Needs Debian's ``chromium`` and the ``playwright`` Python package (no browser download:
``executable_path`` is the system chromium). Run by ``.ci/run`` as ``pytest -m browser``; screenshots go to
``artifacts/browser/``.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
ART = ROOT / "artifacts" / "browser"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"]


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _drawn_fraction(png: Path, background: tuple[float, float, float] | None = None) -> float:
    import matplotlib.image

    img = matplotlib.image.imread(str(png))[..., :3]
    bg = np.asarray(background) if background is not None else np.median(img.reshape(-1, 3), axis=0)
    return float((np.abs(img - bg).sum(axis=2) > 0.08).mean())


# A notebook of this test's own: the Pringle with one singularity of index -1/3 (two fabric pieces), its
# scene after the field stage (Y^c and the singularity) and after the cut (the seams on the surface), and the
# panel with its fabric pieces tab. Each scene gets a class so that the test finds its canvas and check boxes.
SEAMLESS_CELLS = [
    """import warnings

import smocknb
from smocknb.mesh import builtin_mesh
from smocknb.notebook import PipelinePanel, pipeline_scene

pr = smocknb.Pipeline(mesh=builtin_mesh("saddle", 16), pattern="resch_3", field__lines=100,
                      field__singularity=-1)
with warnings.catch_warnings():
    warnings.simplefilter("ignore", RuntimeWarning)
    pr.run(until="field")
field_view = pipeline_scene(pr)
print(sorted(field_view.layers))
w = field_view.widget
w.add_class("test-scene-field")
w""",
    """with warnings.catch_warnings():
    warnings.simplefilter("ignore", RuntimeWarning)
    pr.run(until="cut")
cut_view = pipeline_scene(pr)
print(sorted(cut_view.layers))
w = cut_view.widget
w.add_class("test-scene-cut")
w""",
    """PipelinePanel(pr)""",
]


def _seamless_notebook(path: Path) -> None:
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(src) for src in SEAMLESS_CELLS]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, str(path))


KERNEL_IDLE = """() => { const w = window.jupyterapp.shell.currentWidget;
    const k = w && w.sessionContext && w.sessionContext.session && w.sessionContext.session.kernel;
    return !!k && k.status === 'idle'; }"""


def _run_notebook(pw, chromium: str, port: int, token: str, name: str):
    """Open a notebook in a fresh JupyterLab workspace and run all its cells; returns (browser, page)."""
    url = f"http://127.0.0.1:{port}/lab/workspaces/{uuid.uuid4().hex[:8]}/tree/{name}?reset&token={token}"
    browser = pw.chromium.launch(executable_path=chromium, headless=True, args=ARGS)
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.goto(url)
    page.wait_for_function("window.jupyterapp && window.jupyterapp.shell.currentWidget", timeout=120_000)
    page.wait_for_selector(".jp-Notebook", timeout=120_000)
    time.sleep(3)  # the kernel starts
    with contextlib.suppress(Exception):  # run all only once the kernel is idle (a busy machine starts it late)
        page.wait_for_function(KERNEL_IDLE, timeout=120_000)
    page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
    return browser, page


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("chromium is not installed")
    pytest.importorskip("playwright")
    work = tmp_path_factory.mktemp("lab")
    shutil.copy(ROOT / "notebooks" / "00_quickstart.ipynb", work)
    shutil.copy(ROOT / "notebooks" / "07_pattern_designer.ipynb", work)
    _seamless_notebook(work / "seamless_scene.ipynb")
    port, token = _free_port(), uuid.uuid4().hex
    jupyter = Path(sys.executable).parent / "jupyter"
    proc = subprocess.Popen(
        [str(jupyter), "lab", "--allow-root", "--no-browser", "--ip=127.0.0.1", f"--port={port}",
         f"--IdentityProvider.token={token}", "--LabApp.expose_app_in_browser=True",
         f"--ServerApp.root_dir={work}", "--ServerApp.open_browser=False"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env={**os.environ, "JUPYTER_PLATFORM_DIRS": "1"})
    deadline = time.monotonic() + 240  # JupyterLab starts slowly on a busy machine
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            if time.monotonic() > deadline or proc.poll() is not None:
                proc.terminate()
                pytest.fail("JupyterLab did not start listening within 240 s")
            time.sleep(0.5)
    yield chromium, port, token
    proc.terminate()
    proc.wait(timeout=30)


@pytest.mark.browser
def test_quickstart_in_jupyterlab(lab):
    from playwright.sync_api import sync_playwright

    chromium, port, token = lab
    ART.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        browser, page = _run_notebook(pw, chromium, port, token, "00_quickstart.ipynb")
        # the 3D view: a pythreejs canvas appears in the outputs
        page.wait_for_selector(".jp-OutputArea canvas", timeout=300_000)
        page.wait_for_selector(".smocknb-status-strip", timeout=300_000)
        time.sleep(4)
        canvas = page.locator(".jp-OutputArea canvas").first
        canvas.scroll_into_view_if_needed()
        time.sleep(2)
        canvas.screenshot(path=str(ART / "canvas.png"))
        page.screenshot(path=str(ART / "notebook.png"), full_page=False)
        assert _drawn_fraction(ART / "canvas.png") > 0.02, "the pythreejs canvas shows no mesh"
        # a slider moved in the browser changes the view: the panel's live η slider redraws the Tangram
        panel = page.locator(".smocknb-panel").first
        panel.scroll_into_view_if_needed()
        view = page.locator(".smocknb-closing-view").first
        before = view.inner_html()
        handle = page.locator(".smocknb-eta .ui-slider-handle, .smocknb-eta .noUi-handle").first
        handle.click()
        for _ in range(6):
            page.keyboard.press("ArrowRight")
        page.wait_for_function("(b) => document.querySelector('.smocknb-closing-view').innerHTML !== b",
                               arg=before, timeout=60_000)
        panel.screenshot(path=str(ART / "panel-eta.png"))
        # the panel's Run button works, and Stop is honoured: the notebook's last cells made optimize stale
        # and asked for a run that cannot converge
        strip = page.locator(".smocknb-status-strip").first
        assert "stale" in strip.inner_text()
        label = page.locator(".smocknb-progress-label").first
        page.locator("button.smocknb-run-all").first.click()
        page.wait_for_function("() => /optimize: iteration ([2-9]|[1-9][0-9]+),/.test("
                               "document.querySelector('.smocknb-progress-label').innerText)", timeout=120_000)
        page.locator("button.smocknb-stop").first.click()
        page.wait_for_function("() => !document.querySelector('.smocknb-status-strip').innerText.includes('running')",
                               timeout=120_000)
        stopped_at = int(label.inner_text().split("iteration")[1].split(",")[0])
        assert stopped_at < 4000, label.inner_text()
        assert "optimize: stopped" in strip.inner_text() and "preview: stale" in strip.inner_text()
        panel.screenshot(path=str(ART / "panel-stopped.png"))
        page.locator("button.smocknb-run-all").first.click()
        page.wait_for_function("() => { const t = document.querySelector('.smocknb-status-strip').innerText;"
                               " return !t.includes('stale') && !t.includes('running'); }", timeout=300_000)
        assert "missing" not in strip.inner_text()
        panel.screenshot(path=str(ART / "panel-run.png"))
        browser.close()


@pytest.mark.browser
def test_pattern_designer_in_jupyterlab(lab):
    from playwright.sync_api import sync_playwright

    chromium, port, token = lab
    ART.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        browser, page = _run_notebook(pw, chromium, port, token, "07_pattern_designer.ipynb")
        page.wait_for_selector(".smocknb-designer-verdict", timeout=300_000)
        page.wait_for_selector(".jp-OutputArea canvas", timeout=300_000)  # the forward preview
        time.sleep(2)
        verdict = page.locator(".smocknb-designer-verdict").first
        assert "well-constrained" in verdict.inner_text()
        before = verdict.inner_text()
        # click grid point (0, 0) in the browser: it joins the current line, the verdict is recomputed
        page.locator(".smocknb-designer button[title='(0, 0)']").first.click()
        page.wait_for_function("(b) => document.querySelector('.smocknb-designer-verdict').innerText !== b",
                               arg=before, timeout=60_000)
        page.locator(".smocknb-designer").first.screenshot(path=str(ART / "designer.png"))
        browser.close()


def _toggle(page, scene: str, layer: str, name: str, keep_off: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Screenshot the canvas of ``scene``, untick ``layer``'s check box, screenshot again (both saved under
    ``name``); the box is ticked again unless ``keep_off``. Returns both pictures (h, w, 3) in [0, 1]."""
    import matplotlib.image

    canvas = page.locator(f".{scene} canvas").first
    canvas.scroll_into_view_if_needed()
    time.sleep(2)
    before, after = ART / f"{name}.png", ART / f"{name}-without.png"
    canvas.screenshot(path=str(before))
    box = page.locator(f".{scene} .widget-checkbox").filter(has_text=layer).locator("input").first
    assert box.is_checked(), f"layer {layer!r} is not shown at first"
    box.click()
    time.sleep(2)
    canvas.screenshot(path=str(after))
    if not keep_off:
        box.click()
        time.sleep(1)
    A, B = (matplotlib.image.imread(str(p))[..., :3] for p in (before, after))
    assert A.shape == B.shape
    return A, B


def _changed(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(h, w) bool: pixels that differ between two pictures of one canvas."""
    return np.abs(A - B).sum(axis=2) > 0.08


def _rgb(colour: str) -> np.ndarray:
    return np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)]) / 255.0


@pytest.mark.browser
def test_seamless_scene_in_jupyterlab(lab):
    from playwright.sync_api import sync_playwright

    chromium, port, token = lab
    ART.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        browser, page = _run_notebook(pw, chromium, port, token, "seamless_scene.ipynb")
        try:
            _check_seamless_scene(page)
        except Exception:
            page.screenshot(path=str(ART / "seamless-failed.png"), full_page=True)
            raise
        finally:
            browser.close()


def _check_seamless_scene(page) -> None:
    """The seamless scene after the field stage and after the cut, and the panel's fabric pieces tab."""
    from smocknb.notebook.seamless_views import SEAM_PALETTE, index_colour

    # after the field stage: Y^c on the target and the singularity, coloured by its index
    page.wait_for_selector(".test-scene-field canvas", timeout=300_000)
    time.sleep(4)
    canvas = page.locator(".test-scene-field canvas").first
    canvas.scroll_into_view_if_needed()
    canvas.screenshot(path=str(ART / "seamless-field.png"))
    assert _drawn_fraction(ART / "seamless-field.png") > 0.02, "the seamless scene's canvas is blank"
    labels = page.locator(".test-scene-field .widget-checkbox").all_inner_texts()
    assert "Y^c" in labels and any(t.startswith("singularities -1/3") for t in labels), labels
    A, B = _toggle(page, "test-scene-field", "Y^c", "seamless-field-yc")
    assert _changed(A, B).mean() > 0.005, "hiding Y^c does not change the picture"
    sing = next(t for t in labels if t.startswith("singularities"))
    A, B = _toggle(page, "test-scene-field", sing, "seamless-field-singularity")
    gone = _changed(A, B)
    assert gone.sum() >= 10, "hiding the singularity does not change the picture"
    # the pixels that went away have the colour of index -1/3 (the points are drawn unlit)
    assert np.abs(np.median(A[gone], axis=0) - _rgb(index_colour(-1, 3))).sum() < 0.15
    # after the cut: the closed Tangram on the surface and the seams, one colour per chain
    page.wait_for_selector(".test-scene-cut canvas", timeout=300_000)
    time.sleep(4)
    labels = page.locator(".test-scene-cut .widget-checkbox").all_inner_texts()
    assert {"seams", "closed Tangram"} <= set(labels), labels
    A, B = _toggle(page, "test-scene-cut", "closed Tangram", "seamless-cut-tangram", keep_off=True)
    assert _changed(A, B).mean() > 0.005, "hiding the closed Tangram does not change the picture"
    A, B = _toggle(page, "test-scene-cut", "seams", "seamless-cut-seams")  # the Tangram hidden: seams in view
    gone = _changed(A, B)
    assert gone.sum() >= 20, "hiding the seams does not change the picture"
    # the seam pixels carry the chain colours (the first two chains: the Pringle's cut has two)
    for colour in SEAM_PALETTE[:2]:
        near = np.abs(A[gone] - _rgb(colour)).sum(axis=1) < 0.3
        assert near.sum() >= 3, f"no pixel of the seam colour {colour}"
    # the panel's fabric pieces tab: both sides of every seam, labelled
    page.wait_for_selector(".smocknb-panel", timeout=300_000)
    panel = page.locator(".smocknb-panel").first
    panel.scroll_into_view_if_needed()
    panel.locator(".lm-TabBar-tab", has_text="fabric pieces").first.click()
    page.wait_for_selector(".smocknb-panel g.smocknb-seam", state="visible", timeout=60_000)
    sides = panel.locator("g.smocknb-seam")
    tags = {sides.nth(i).get_attribute("data-side") for i in range(sides.count())}
    assert tags == {"a", "b"}, tags
    assert panel.locator("g.smocknb-piece").count() >= 2
    panel.screenshot(path=str(ART / "seamless-fabric-pieces.png"))
