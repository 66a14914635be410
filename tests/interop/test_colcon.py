"""The colcon-installed package (launch_scripts/colcon_build.sh: package.xml, colcon-ros-cargo,
cargo-ament-build): its layout, and the installed node run from another working
directory, with the command line launch/arm8r.launch.py gives, finding its URDF in
share/arm8r/.

run_tests.sh builds the package and sets ARM8R_COLCON_PREFIX (its install prefix,
`<ws>/install/arm8r`); without it these tests are skipped.
"""

import importlib.util
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import DomainLease, Ros, a8
from std_msgs.msg import String

PREFIX = os.environ.get("ARM8R_COLCON_PREFIX")
pytestmark = pytest.mark.skipif(not PREFIX, reason="ARM8R_COLCON_PREFIX not set (run_tests.sh sets it)")


def prefix():
    return Path(PREFIX)


def test_the_install_has_the_node_and_its_data():
    p = prefix()
    assert os.access(p / "lib" / "arm8r" / "arm8r", os.X_OK)
    share = p / "share" / "arm8r"
    for rel in ("urdf/arm8r.urdf", "config/default.yaml", "launch/arm8r.launch.py", "package.xml"):
        assert (share / rel).is_file(), rel
    assert (p / "share" / "ament_index" / "resource_index" / "packages" / "arm8r").exists()
    assert "<build_type>ament_cargo</build_type>" in (share / "package.xml").read_text()


def test_the_installed_node_finds_its_urdf_in_share(tmp_path):
    share = prefix() / "share" / "arm8r"
    spec = importlib.util.spec_from_file_location("installed_launch", share / "launch" / "arm8r.launch.py")
    launch = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(launch)
    # What `ros2 launch arm8r arm8r.launch.py namespace:=inst` runs: the installed binary.
    cmd = launch.command_line(prefix() / "lib" / "arm8r" / "arm8r", {"namespace": "inst"})
    lease = DomainLease()
    env = dict(os.environ, ROS_DOMAIN_ID=str(lease.id))
    env.pop("AMENT_PREFIX_PATH", None)
    err = tmp_path / "installed.stderr"
    with open(err, "w") as f:
        proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=f)
    ros = Ros(lease.id, name="colcon_probe")
    try:
        desc = ros.subscribe(String, "/inst/robot_description", a8.latched_qos())
        ros.wait_until(lambda: desc.items or proc.poll() is not None, 15, "/inst/robot_description")
        assert proc.poll() is None, err.read_text()
        assert "<robot" in desc.last().data
        end = time.monotonic() + 5
        while "up: domain" not in err.read_text() and time.monotonic() < end:
            time.sleep(0.05)
        line = next(l for l in err.read_text().splitlines() if "up: domain" in l)
        assert f"joints from {share / 'urdf' / 'arm8r.urdf'}" in line, line
    finally:
        ros.close()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(5)
        lease.release()
    assert rc == 0, err.read_text()
