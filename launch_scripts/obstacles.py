#!/usr/bin/env python3
"""Thin wrapper: `.venv/bin/python launch_scripts/obstacles.py ...` runs arm8r_tools.obstacles
(also installed as the console script arm8r-obstacles). --help for the options."""

import sys

from arm8r_tools.obstacles import main

if __name__ == "__main__":
    sys.exit(main())
