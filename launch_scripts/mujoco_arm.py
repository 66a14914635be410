#!/usr/bin/env python3
"""Thin wrapper: `.venv/bin/python launch_scripts/mujoco_arm.py ...` runs arm8r_tools.mujoco_arm
(also installed as the console script arm8r-mujoco-arm). --help for the options."""

import sys

from arm8r_tools.mujoco_arm import main

if __name__ == "__main__":
    sys.exit(main())
