"""The live view's own page in a real browser: headless Debian chromium, driven over the
DevTools protocol (a websocket, from Python). The page must draw the arm where
/joint_states (rclpy) says, show the node's status, and a click must move the goal and
then the arm. The screenshot it takes is docs/img/live-view.png (written there when
ARM8R_SAVE_SCREENSHOT=1)."""

import base64
import io
import json
import math
import os
import shutil
import socket
import subprocess
import time
import urllib.request
from pathlib import Path

import pytest
from conftest import FAST, REPO, a8
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from websockets.sync.client import connect


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


PORT = free_port()
GOAL = (3.0, 1.0)
OBSTACLE = (1.5, 2.5, 0.2)
NODE_PARAMS = dict(FAST, goal=list(GOAL), obstacles=list(OBSTACLE), **{"foxglove.port": PORT})
WIDTH, HEIGHT = 1000, 760
ORANGE, GREEN = (255, 128, 0), (26, 198, 51)  # the page's link and goal colours

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="no chromium: launch_scripts/run_tests.sh installs Debian's chromium with apt-get "
    "where it can (root and apt-get); the browser test of the live view is skipped",
)


class Chromium:
    """Headless chromium with a fresh profile, one page, spoken to over DevTools."""

    def __init__(self, workdir):
        profile = Path(workdir) / "chromium-profile"
        profile.mkdir()
        self.log = open(Path(workdir) / "chromium.log", "w")
        self.proc = subprocess.Popen(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={profile}", "--remote-debugging-address=127.0.0.1",
             "--remote-debugging-port=0", f"--window-size={WIDTH},{HEIGHT}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=self.log)
        active = profile / "DevToolsActivePort"
        end = time.monotonic() + 30
        while not (active.exists() and active.read_text().count("\n") >= 1) and time.monotonic() < end:
            assert self.proc.poll() is None, "chromium exited: " + (Path(workdir) / "chromium.log").read_text()[-2000:]
            time.sleep(0.1)
        port = int(active.read_text().split()[0])
        targets = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10).read())
        page = next(t for t in targets if t["type"] == "page")
        self.ws = connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=10)
        self.next_id = 0
        self.call("Emulation.setDeviceMetricsOverride", width=WIDTH, height=HEIGHT,
                  deviceScaleFactor=1, mobile=False)

    def call(self, method, **params):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv(30))
            if msg.get("id") == self.next_id:
                assert "error" not in msg, msg
                return msg["result"]

    def eval(self, expr):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True)
        assert "exceptionDetails" not in r, r
        return r["result"].get("value")

    def wait(self, expr, timeout, what):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            # The page may not be there yet: an exception counts as not yet.
            r = self.call("Runtime.evaluate", expression=expr, returnByValue=True)
            if "exceptionDetails" not in r and r["result"].get("value"):
                return
            time.sleep(0.1)
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def model(self):
        """What the page drew last (its #model element's data)."""
        d = self.eval("JSON.stringify(document.getElementById('model').dataset)")
        d = json.loads(d)
        return {k: (json.loads(v) if k in ("view", "map", "pointsPx", "lastGoal") else v) for k, v in d.items()}

    def screenshot(self):
        from PIL import Image

        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return png, Image.open(io.BytesIO(png)).convert("RGB")

    def click(self, x, y):
        for kind in ("mousePressed", "mouseReleased"):
            self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)

    def close(self):
        try:
            self.ws.close()
        finally:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
            self.log.close()


def canvas_offset(browser):
    r = browser.eval("JSON.stringify(document.getElementById('view').getBoundingClientRect())")
    r = json.loads(r)
    return r["left"], r["top"]


def near(c, want, tol=40):
    return all(abs(a - b) <= tol for a, b in zip(c, want))


def colour_near(img, x, y, want, radius=2):
    """Whether some pixel within `radius` of (x, y) has colour `want` (anti-aliasing)."""
    for dx in range(-radius, radius + 1):
        for dy in range(-radius, radius + 1):
            if near(img.getpixel((int(round(x)) + dx, int(round(y)) + dy)), want):
                return True
    return False


def test_the_page_draws_the_arm_where_joint_states_say_and_a_click_moves_the_goal(arm8r, tmp_path):
    ros = arm8r.ros
    # A deep history: rclpy is not spun while the browser is being asked, and the tick the
    # page drew must still be there afterwards (10 s at 100 Hz).
    js = ros.subscribe(JointState, "/joint_states", qos=1000)
    diag = ros.subscribe(DiagnosticArray, "/diagnostics")
    eps = FAST["eps"]

    def error_to(goal):
        x, y = arm8r.arm.fk(arm8r.arm.positions(js.last()))[-1]
        return math.hypot(x - goal[0], y - goal[1])

    def same_tick(view):
        """The kinematics of the /joint_states message stamped like `view`."""
        stamp = lambda m: m.header.stamp.sec * 10**9 + m.header.stamp.nanosec  # noqa: E731
        ros.wait_until(lambda: any(stamp(m) == view["stamp"]["sec"] * 10**9 + view["stamp"]["nsec"] for m in js.msgs), 2, "that tick's joint state")
        m = next(m for m in js.msgs if stamp(m) == view["stamp"]["sec"] * 10**9 + view["stamp"]["nsec"])
        return arm8r.arm.fk(arm8r.arm.positions(m))

    ros.wait_until(lambda: js.items and error_to(GOAL) < 3 * eps, 30, "the configured goal reached")
    browser = Chromium(tmp_path)
    try:
        browser.call("Page.navigate", url=f"http://127.0.0.1:{PORT}/")
        browser.wait("+document.getElementById('model').dataset.frames > 10", 20, "frames drawn")
        ros.spin(0.5)

        # The page's arm is the kinematics of the /joint_states of the same tick.
        m = browser.model()
        pts = same_tick(m["view"])
        assert len(m["view"]["points"]) == len(pts)
        for (x, y), (vx, vy) in zip(pts, m["view"]["points"]):
            assert math.hypot(x - vx, y - vy) < 1e-9, (pts, m["view"]["points"])
        mp = m["map"]
        px = [(mp["ox"] + x * mp["scale"], mp["oy"] - y * mp["scale"]) for x, y in pts]
        for (ax, ay), (bx, by) in zip(px, m["pointsPx"]):
            assert math.hypot(ax - bx, ay - by) < 0.5
        # The status shown is the drawn tick's, and (once the arm has settled, the 1 Hz
        # diagnostics caught up) the one /diagnostics reports.
        def shown():
            code, view = json.loads(browser.eval(
                "JSON.stringify([document.getElementById('status').dataset.code,"
                " document.getElementById('model').dataset.view])"))
            assert code == str(json.loads(view)["status"]["code"]), "the header shows the drawn tick"
            return code

        ros.wait_until(
            lambda: diag.items and shown() == a8.diag_values(diag.last())[2]["status_code"] == "1",
            15, "goal reached (status code 1) on the page and in /diagnostics")

        # The screenshot: orange at the middle of every link, green at the goal.
        left, top = canvas_offset(browser)
        _, img = browser.screenshot()
        for (ax, ay), (bx, by) in zip(px, px[1:]):
            mx, my = left + (ax + bx) / 2, top + (ay + by) / 2
            assert colour_near(img, mx, my, ORANGE), (mx, my, img.getpixel((int(mx), int(my))))
        gx, gy = left + mp["ox"] + GOAL[0] * mp["scale"], top + mp["oy"] - GOAL[1] * mp["scale"]
        assert colour_near(img, gx, gy, GREEN, radius=4), img.getpixel((int(gx), int(gy)))

        # A click sets the goal: the node says so in /diagnostics and the arm goes there.
        target = (2.0, 4.0)
        cx, cy = left + mp["ox"] + target[0] * mp["scale"], top + mp["oy"] - target[1] * mp["scale"]
        browser.click(cx, cy)
        browser.wait("document.getElementById('model').dataset.goalsSent === '1'", 5, "the goal sent")
        sent = browser.model()["lastGoal"]
        assert math.hypot(sent[0] - target[0], sent[1] - target[1]) < 2 / mp["scale"], sent
        ros.wait_until(
            lambda: all(abs(float(v) - w) < 2e-6 for v, w in zip(a8.diag_values(diag.last())[2]["goal"].split(), sent)),
            5, "the clicked goal in /diagnostics")
        ros.wait_until(lambda: error_to(sent) < 3 * eps, 40, "the clicked goal reached")
        ros.spin(0.5)
        m = browser.model()
        assert math.hypot(m["view"]["goal"][0] - sent[0], m["view"]["goal"][1] - sent[1]) < 1e-9
        for (x, y), (vx, vy) in zip(same_tick(m["view"]), m["view"]["points"]):
            assert math.hypot(x - vx, y - vy) < 1e-9
        png, img = browser.screenshot()
        gx, gy = left + mp["ox"] + sent[0] * mp["scale"], top + mp["oy"] - sent[1] * mp["scale"]
        assert colour_near(img, gx, gy, GREEN, radius=4)
        (tmp_path / "live-view.png").write_bytes(png)
        if os.environ.get("ARM8R_SAVE_SCREENSHOT") == "1":
            (REPO / "docs" / "img" / "live-view.png").write_bytes(png)
    finally:
        browser.close()
