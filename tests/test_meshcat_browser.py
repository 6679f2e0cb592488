"""The Meshcat view in a real browser (headless Chromium): the live page and the saved
HTML replay (lola.experiment.save_html, what --html writes) draw the standing robot, seen
against the same view of an empty scene."""

from __future__ import annotations

import contextlib
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
import os
import shutil
import subprocess
import threading
import time

import numpy as np
import pytest

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
BROWSER = next((p for p in map(shutil.which, BROWSERS) if p is not None), None)
WIDTH_PX, HEIGHT_PX = 640, 480
#: A camera looking at the standing robot: it fills the middle of the picture.
CAMERA = {"camera_in_world": [2.2, -1.2, 1.2], "target_in_world": [0.0, 0.0, 0.8]}

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(BROWSER is None, reason="no Chromium or Chrome on PATH (Debian: "
                       "apt-get install chromium; .ci/run installs it where it can)"),
]


def _meshcat():
    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.host = "localhost"
    meshcat = Meshcat(params)
    meshcat.SetCameraPose(**CAMERA)
    return meshcat


@pytest.fixture(scope="module")
def scenes():
    """(Meshcat showing the standing robot, Meshcat with nothing added), same camera."""
    from lola.diagram import build_walk_diagram
    from lola.scenario import DIAGRAMS_DIR, load_scenario
    from lola.experiment import start_simulator

    robot = _meshcat()
    walk = build_walk_diagram(load_scenario(DIAGRAMS_DIR / "walk.yaml"), meshcat=robot)
    start_simulator(walk)  # its initialization publishes: the visualizers draw the robot
    return robot, _meshcat()


def _screenshot(url: str, path, wait: str) -> np.ndarray:
    """The page at url as an (H, W, 3) RGB array in [0, 1], taken by headless Chromium.
    wait: the flag that lets the page draw before the picture is taken."""
    from matplotlib.image import imread

    cmd = [BROWSER, "--headless", "--disable-gpu", "--hide-scrollbars",
           f"--window-size={WIDTH_PX},{HEIGHT_PX}", wait, f"--screenshot={path}", url]
    if os.geteuid() == 0:
        cmd.insert(1, "--no-sandbox")  # Chromium refuses to run as root with its sandbox
    subprocess.run(cmd, check=True, capture_output=True, timeout=300, cwd=path.parent)
    image = imread(path)
    assert image.shape[:2] == (HEIGHT_PX, WIDTH_PX)
    return image[..., :3]


def _changed_share(a: np.ndarray, b: np.ndarray, rows: slice, cols: slice) -> float:
    """Share of the pixels in the window whose colour differs by more than 0.1 in a
    channel."""
    return float(np.mean(np.any(np.abs(a[rows, cols] - b[rows, cols]) > 0.1, axis=-1)))


def _assert_robot_drawn(robot: np.ndarray, empty: np.ndarray) -> None:
    middle = (slice(HEIGHT_PX // 4, 3 * HEIGHT_PX // 4),
              slice(2 * WIDTH_PX // 5, 3 * WIDTH_PX // 5))
    sky = (slice(0, HEIGHT_PX // 5), slice(0, WIDTH_PX // 3))  # above the robot, left
    assert _changed_share(robot, empty, *middle) > 0.3  # measured 0.72 (the robot not drawn: 0.02)
    assert _changed_share(robot, empty, *sky) < 0.02  # the same page otherwise


def test_the_saved_html_replay_draws_the_robot(scenes, tmp_path):
    from lola.experiment import save_html

    shots = []
    for name, meshcat in zip(("robot", "empty"), scenes):
        html = tmp_path / f"{name}.html"
        save_html(meshcat, html)
        shots.append(_screenshot(html.as_uri(), tmp_path / f"{name}.png",
                                 "--virtual-time-budget=10000"))
    _assert_robot_drawn(*shots)


@contextlib.contextmanager
def _page_that_loads_late(url: str, delay_s: float):
    """The URL of a local page showing ``url`` in a frame, whose load ends ``delay_s``
    after it starts (it waits for an image served that late): the live Meshcat page
    draws the scene its websocket brings after its own load, and a headless screenshot
    is taken when the load ends (--virtual-time-budget never ends with the websocket
    open)."""
    frame = (f'<html><body style="margin:0"><iframe src="{url}" style="border:0;'
             f'width:{WIDTH_PX}px;height:{HEIGHT_PX}px"></iframe>'
             '<img src="/late.gif" style="display:none"></body></html>').encode()
    gif = (b"GIF89a\x01\x00\x01\x00\x80\x00\x00\x00\x00\x00\xff\xff\xff!\xf9\x04\x01"
           b"\x00\x00\x00\x00,\x00\x00\x00\x00\x01\x00\x01\x00\x00\x02\x02D\x01\x00;")

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):
            if self.path == "/late.gif":
                time.sleep(delay_s)
                body, kind = gif, "image/gif"
            else:
                body, kind = frame, "text/html"
            self.send_response(200)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    server = ThreadingHTTPServer(("localhost", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://localhost:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


def test_the_live_meshcat_page_draws_the_robot(scenes, tmp_path):
    shots = []
    for name, meshcat in zip(("robot", "empty"), scenes):
        with _page_that_loads_late(meshcat.web_url(), 15.0) as url:
            shots.append(_screenshot(url, tmp_path / f"{name}.png", "--timeout=120000"))
    _assert_robot_drawn(*shots)
