#!/usr/bin/env python3
"""Thin wrapper: `.venv/bin/python launch_scripts/record_plot.py ...` runs arm8r_tools.record_plot
(also installed as the console script arm8r-record-plot). --help for the options."""

import sys

from arm8r_tools.record_plot import main

if __name__ == "__main__":
    sys.exit(main())
