#!/usr/bin/env python3
"""Thin wrapper: `.venv/bin/python launch_scripts/monitor.py ...` runs arm8r_tools.monitor
(also installed as the console script arm8r-monitor). --help for the options."""

import sys

from arm8r_tools.monitor import main

if __name__ == "__main__":
    sys.exit(main())
