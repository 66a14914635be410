#!/usr/bin/env python3
"""Thin wrapper: `.venv/bin/python launch_scripts/moving_obstacle.py ...` runs
arm8r_tools.moving_obstacle (also installed as the console script arm8r-moving-obstacle).
--help for the options."""

import sys

from arm8r_tools.moving_obstacle import main

if __name__ == "__main__":
    sys.exit(main())
