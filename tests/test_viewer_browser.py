"""``tetsprite view`` end to end in headless Chromium (selenium + chromium-driver):
the rendered image appears, a drag changes it, transfer-function edits (the
opacity slider, a node of the colour-opacity editor) change it, "save image"
writes a PNG and offers it, and Ctrl-C stops the server cleanly.  Skips with the reason where
the web packages, a browser or EGL are missing."""

import importlib
import io
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

pytestmark = pytest.mark.gl

STARTUP_S = 60


def _need(module, hint):
    try:
        return importlib.import_module(module)
    except ImportError:
        pytest.skip(f"{module} is not installed ({hint})")


def _browser():
    chromium = shutil.which("chromium") or shutil.which("chromium-browser") \
        or shutil.which("google-chrome")
    driver = shutil.which("chromedriver")
    if not chromium or not driver:
        pytest.skip("no headless Chromium: apt-get install chromium chromium-driver "
                    "(`make test` does it)")
    return chromium, driver


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def small_mesh(tmp_path_factory):
    import meshio
    from tetsprite.sorter import seismic_grid
    m = seismic_grid(8)
    path = tmp_path_factory.mktemp("view") / "grid.vtu"
    meshio.write(path, meshio.Mesh(np.asarray(m.points), [("tetra", np.asarray(m.tets))],
                                   point_data={"seismic": np.asarray(m.field("seismic"))}))
    return path


class Server:
    """``tetsprite view`` in a child process; its output collected by a thread."""

    def __init__(self, mesh, port, out):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "tetsprite", "view", str(mesh), "--port", str(port),
             "--no-browser", "--out", str(out), "--backend", "numpy"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.lines, self.url = [], None
        self._got_url = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line)
            if line.startswith("tetsprite view: http"):
                self.url = line.split()[2]
                self._got_url.set()
        self._got_url.set()

    def wait_url(self):
        self._got_url.wait(STARTUP_S)
        if self.url is None:
            self.stop()
            out = "".join(self.lines)
            if "no EGL" in out or "GLUnavailable" in out or "needs the web packages" in out:
                pytest.skip(out.strip().splitlines()[-1])
            pytest.fail(f"tetsprite view did not print its URL:\n{out}")
        return self.url

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                return self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
                return None
        return self.proc.returncode


def _image(driver):
    from PIL import Image
    png = driver.find_element("css selector", "#view").screenshot_as_png
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.float64)


def _stats(driver):
    from selenium.common.exceptions import NoSuchElementException
    try:
        return driver.find_element("css selector", "#stats").text
    except NoSuchElementException:         # the page is still loading
        return ""


def _wait(what, predicate, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value is not None and value is not False and (not isinstance(value, str) or value):
            return value
        time.sleep(0.2)
    pytest.fail(f"timed out waiting for {what}")


def _changed_full_frame(driver, before, min_diff=2.0):
    """Wait for a full frame that differs from ``before`` (mean |diff| in 0..255)."""
    def check():
        if not _stats(driver).startswith("full"):
            return None
        img = _image(driver)
        if img.shape == before.shape and np.abs(img - before).mean() > min_diff:
            return img
        return None
    return _wait("a changed full frame", check)


def test_view_in_headless_chromium(small_mesh, tmp_path):
    _need("trame", "pip install 'tetsprite[view]'")
    webdriver = _need("selenium.webdriver", "pip install selenium")
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys
    from tetsprite.viewer.app import BACKGROUND
    chromium, chromedriver = _browser()

    server = Server(small_mesh, _free_port(), tmp_path)
    driver = None
    try:
        url = server.wait_url()
        assert url.startswith("http://127.0.0.1:")
        opts = Options()
        opts.binary_location = chromium
        for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                  "--window-size=1200,800"):
            opts.add_argument(a)
        driver = webdriver.Chrome(service=Service(chromedriver), options=opts)
        driver.set_page_load_timeout(30)
        # without the URL's secret the page gets no connection: no controls, no image
        assert "?secret=" in url
        driver.get(url.split("?")[0])
        time.sleep(4)
        assert driver.find_elements("css selector", "#view") == []
        driver.get(url)

        # the rendered image appears: a full frame, most of it not background
        _wait("the first full frame", lambda: _stats(driver).startswith("full"), STARTUP_S)
        first = _image(driver)
        bg = np.array(BACKGROUND) * 255
        covered = (np.abs(first - bg).max(axis=-1) > 8).mean()
        assert covered > 0.05, f"only {covered:.1%} of the view differs from the background"

        # a drag rotates the data: the image changes
        view = driver.find_element("css selector", "#view")
        ActionChains(driver).move_to_element(view).click_and_hold() \
            .move_by_offset(40, 0).move_by_offset(40, 10).release().perform()
        dragged = _changed_full_frame(driver, first)

        # a transfer-function edit (the opacity scale, by keyboard) changes it
        thumb = driver.find_element("css selector", "#opacity .v-slider-thumb, "
                                                     ".v-slider-thumb[role=slider]")
        thumb.send_keys(Keys.END)
        edited = _changed_full_frame(driver, dragged)
        assert edited.mean() > dragged.mean()           # more extinction: more colour

        # an edit in the colour-opacity editor: the top opacity node dragged down
        editor = driver.find_element("css selector", ".color-opacity-editor-opacity-container")
        w, h = editor.rect["width"], editor.rect["height"]
        ActionChains(driver).move_to_element_with_offset(editor, int(w / 2 - 8), int(-h / 2 + 8)) \
            .click_and_hold().move_by_offset(0, int(h / 2)).release().perform()
        fainter = _changed_full_frame(driver, edited)
        assert fainter.mean() < edited.mean()           # less extinction: less colour

        # "save image" writes the full frame on the server and offers it as a download
        driver.find_element("css selector", "#save-image").click()
        link = _wait("the download link", lambda: driver.find_element(
            "css selector", "#download").get_attribute("href") or None)
        assert link.startswith("data:image/png;base64,")
        saved = _wait("the saved PNG", lambda: sorted(tmp_path.glob("*.png")) or None)
        from PIL import Image
        with Image.open(saved[0]) as im:
            assert im.size[0] > 100 and im.size[1] > 100
    finally:
        if driver is not None:
            driver.quit()
        code = server.stop()
    out = "".join(server.lines)
    assert code == 0, f"tetsprite view exited with {code} after Ctrl-C:\n{out}"
    assert "stopped" in out and "Traceback" not in out, out


def test_port_in_use_is_a_clear_error(small_mesh, tmp_path):
    _need("trame", "pip install 'tetsprite[view]'")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "tetsprite", "view", str(small_mesh),
                            "--port", str(port), "--no-browser", "--out", str(tmp_path)],
                           capture_output=True, text=True, timeout=STARTUP_S)
    assert r.returncode == 1
    assert f"port {port} on 127.0.0.1 is in use" in r.stderr and "--port" in r.stderr
    assert "Traceback" not in r.stderr
