"""arm8r_tools: the rclpy side of arm8r (goal and obstacle tools, monitoring, recording,
plotting, and a MuJoCo-simulated arm for external mode).

Each tool is a module with a ``main(argv=None)`` that returns a process exit code; the
console scripts (``arm8r-set-goal``, ...) and the thin wrappers in ``launch_scripts/``
(``set_goal.py``, ...) call it. ``python -m arm8r_tools TOOL ...`` does the same.
"""

__version__ = "0.2.0"
